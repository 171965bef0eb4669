"""``jumpopt export``: the table a robot's controller runs (the paper's Fig. 7 flow), from a result folder.

What ``jumpopt track`` executes, tick by tick, written for a controller to run: per tick k (t_k = k T,
T = 1 / ``--rate-hz``, by default the config's ``tracking.controller.sample_time_ms``) the reference angles
θ_ref and rates θ̇_ref and the feed-forward torque τ_ff of eq. (26) per joint, at the joint and at the motor
(τ_ff / γ), for both halves of the plan: the stance's and the flight's, as
:class:`jumpopt.sim.controller.Reference` holds them (a late takeoff's stance runs on at takeoff's rates; the
flight holds its apex). ``plan_phase`` (0 stance, 1 flight) is the half the paper's time-indexed controller
follows at each tick (``phase_source: plan``: the switch at the plan's takeoff tick); a controller with a
contact sensor (``phase_source: contact``) picks the half by the contact it senses. The header
(``export.json``, and the file's own header) holds the rest of the law: the gains Kp, Kd, the period, the
measurement delay, the phase source, the switch tick, the motor envelope the command is clipped to (joint
side, in closed form: τ_ul(θ̇) = min(τ_max, a − b θ̇), τ_ll(θ̇) = max(−τ_max, −a − b θ̇)), the plan's apex
figures, and the provenance (config, result folder, its verification and trust, jumpopt's version, the
fingerprint of the config and the code).

Formats: ``csv`` (header lines ``# key = <json>``, then one row per tick), ``json`` (the header and one
list per column), ``c-header`` (``#define`` constants and ``static const double`` arrays, every number
printed to 17 significant digits, so it reads back exactly). :func:`read_table` reads the csv and json
forms back into the :class:`Reference` and :class:`Gains` that ``track`` runs, exactly; ``tests/test_export.py``
runs a controller written from the table alone (its columns and header) and gets ``track``'s trials.

Export tracks the nominal robot from the table it writes (its reference and gains, at its rate: ``tracked_from_this
_table``), so a table at another rate, or from an edited ``trajectory.csv`` (its sha256 is in the provenance),
carries its own verdict beside the folder's.

Output: a fresh folder (default ``RESULT_DIR/export``; never RESULT_DIR or a folder holding it) with
``controller.<csv|json|h>`` and ``export.json``, written whole (``--force`` to replace it). Exit status: 0 when
the plan is verified (its summary.json) and the nominal robot tracked from the table is within tracking's
thresholds; 3 otherwise (the table is written, with the reason); 2 bad input.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
from dataclasses import dataclass
from importlib.metadata import version as _package_version
from pathlib import Path

import numpy as np

from jumpopt.app.atomic_files import write_json
from jumpopt.app.provenance import fingerprint
from jumpopt.app.result_folder import refuse_over_input, write_result
from jumpopt.app.track import load_plan, plan_verification
from jumpopt.config.schema import Config, ConfigError
from jumpopt.robot.layout import JOINTS
from jumpopt.robot.model import robot_of
from jumpopt.sim.controller import Gains, Reference
from jumpopt.sim.trials import nominal_checks, run_trial, trial_gains

FORMATS = {"csv": "csv", "json": "json", "c-header": "h"}     #: format -> file suffix
HALVES = ("stance", "flight")
#: per half and joint, the quantities of a tick: (column stem, unit suffix)
QUANTITIES = (("theta_ref", "rad"), ("dtheta_ref", "rad_per_s"), ("tau_ff", "Nm"), ("tau_ff_motor", "Nm"))
TABLE_FORMAT = "jumpopt-controller-table/1"
MAX_RATE_HZ = 100_000.0


def columns() -> list[str]:
    """The table's columns, in order: tick, t_s, plan_phase, then per half, quantity and joint."""
    return ["tick", "t_s", "plan_phase"] + [f"{h}_{j}_{q}_{u}" for h in HALVES for q, u in QUANTITIES
                                             for j in JOINTS]


@dataclass(frozen=True)
class ControllerTable:
    """The exported table: ``header`` (what :func:`header` gives) and one array per column."""
    header: dict
    data: dict

    @property
    def n_ticks(self) -> int:
        return len(self.data["t_s"])

    def gains(self) -> Gains:
        g = self.header["gains"]
        return Gains(tuple(g["kp_Nm_per_rad"]), tuple(g["kd_Nm_s_per_rad"]))

    def reference(self) -> Reference:
        """The :class:`Reference` the table was sampled from (what ``track``'s controller reads)."""
        h = self.header
        pick = {q: {half: np.column_stack([self.data[f"{half}_{j}_{q}_{u}"] for j in JOINTS]) for half in HALVES}
                for q, u in QUANTITIES}
        return Reference(h["sample_time_s"], np.asarray(self.data["t_s"], float), pick["theta_ref"],
                         pick["dtheta_ref"], pick["tau_ff"], h["plan"]["takeoff_time_s"], h["plan"]["apex_time_s"],
                         dict(h["plan"]["apex"]), h["plan"]["initial_cog_height_m"])


def _envelope(cfg: Config) -> dict:
    """The joint-side envelope the controller's command is clipped to (eqs 39-41 with the controller's torque
    margin, as the trials use it), in closed form."""
    m = dataclasses.replace(cfg.robot.motor, torque_margin=cfg.tracking.controller.torque_margin)
    g = m.gear_ratio
    return {"tau_max_Nm": m.max_joint_torque,
            "line_intercept_Nm": g * m.torque_constant * m.supply_voltage / m.resistance,
            "line_slope_Nm_s_per_rad": g * g * m.torque_constant * m.back_emf_constant / m.resistance,
            "rule": "tau_ul(dtheta) = min(tau_max, a - b dtheta), tau_ll(dtheta) = max(-tau_max, -a - b dtheta); "
                    "a = line_intercept_Nm, b = line_slope_Nm_s_per_rad (eqs 39-41 at the joint, torque margin "
                    "tracking.controller.torque_margin). In track the motor (the plant) delivers the command "
                    "clipped to this at the joint's instantaneous rate; a controller may clip its command to it "
                    "at the measured rate. The plan itself kept within the tighter plan_torque_margin",
            "torque_margin": m.torque_margin, "gear_ratio": g}


def _recorded_trust(result_dir) -> str:
    """The trust level the result folder's ``summary.json`` records ("unknown" where it records none)."""
    try:
        level = json.loads((Path(result_dir) / "summary.json").read_text())["trust"]["level"]
    except (OSError, ValueError, KeyError, TypeError):
        return "unknown"
    return level if isinstance(level, str) else "unknown"


#: what the table's joints are (robot/layout.py, paper eqs 11-12): angles from the link above, radians
JOINT_MEANING = {
    "theta1": "hip: the thigh's angle from the body (the thigh points along phi + theta1 from the downward "
              "vertical, positive towards +x)",
    "theta2": "knee: flexion positive (the shin points along phi + theta1 - theta2)"}


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _leaves_range_tick(theta, lo, hi) -> int | None:
    """The first tick at which a half's reference angles leave the joint ranges (None: never)."""
    out = np.flatnonzero(np.any((theta < lo) | (theta > hi), axis=1))
    return int(out[0]) if len(out) else None


def build_table(result_dir, rate_hz: float | None = None) -> tuple[Config, ControllerTable]:
    """The controller table of a result folder at ``rate_hz`` (None: the config's controller period); returns
    (the config the table runs under: the folder's, with that period, and the table)."""
    cfg, plan = load_plan(result_dir)
    ctrl = cfg.tracking.controller
    config_period = ctrl.sample_time
    if rate_hz is not None:
        if 1.0 / rate_hz > plan.t_takeoff / 10:
            raise ConfigError(f"--rate-hz = {rate_hz!r}: expected a rate of at least 10 ticks over the plan's stance "
                              f"({math.ceil(10 / plan.t_takeoff)} Hz and above)")
        cfg = dataclasses.replace(cfg, tracking=dataclasses.replace(
            cfg.tracking, controller=dataclasses.replace(ctrl, sample_time=1.0 / rate_hz)))
        ctrl = cfg.tracking.controller
    robot = robot_of(cfg.robot)
    ref = Reference.from_trajectory(plan, ctrl.sample_time, robot)
    gains = trial_gains(cfg)
    n = len(ref.t)
    switch = int(np.ceil(ref.t_takeoff / ref.sample_time - 1e-9))      # as TrackingController's "plan" source
    data = {"tick": np.arange(n), "t_s": ref.t, "plan_phase": (np.arange(n) >= switch).astype(int)}
    m = cfg.robot.motor
    for half in HALVES:
        values = {"theta_ref": ref.theta[half], "dtheta_ref": ref.dtheta[half], "tau_ff": ref.tau_ff[half],
                  "tau_ff_motor": ref.tau_ff[half] / m.gear_ratio}
        for q, u in QUANTITIES:
            for i, j in enumerate(JOINTS):
                data[f"{half}_{j}_{q}_{u}"] = np.asarray(values[q][:, i], float)
    verification = plan_verification(result_dir)
    lo, hi = robot.joint_min, robot.joint_max
    apex_tick = int(np.floor(ref.t_end / ref.sample_time + 1e-9))
    stance_out = _leaves_range_tick(ref.theta["stance"], lo, hi)
    post = cfg.initial_posture
    rd = Path(result_dir)
    header = {
        "format": TABLE_FORMAT,
        "sample_time_s": ref.sample_time, "rate_hz": 1.0 / ref.sample_time, "n_ticks": n,
        "measurement_delay_s": ctrl.delay, "phase_source": ctrl.phase_source, "plan_flight_tick": switch,
        "flight_clock": "with phase_source contact: the flight half's tick index is shifted so that the first tick "
                        "the robot is seen in flight reads the flight half at plan_flight_tick (k_flight = clip(k - "
                        "(k_first_flight - plan_flight_tick), 0, n_ticks - 1)); with plan: tick k reads row k of the "
                        "half plan_phase names",
        "law": "tau = tau_ff[k] + Kp (theta_ref[k] - theta) + Kd (dtheta_ref[k] - dtheta) (eq. 26) per joint, from "
               "the joint angles and rates measured measurement_delay_s before tick k (a property of the robot's "
               "sensing: 0 in the plan's model), held until tick k+1",
        "feed_forward": "tau_ff[k] is the plan's mean torque over [t_k, t_k + T] (8 samples), not its value at t_k: "
                        "re-export for another rate rather than resample",
        "joints": list(JOINTS), "joint_meaning": JOINT_MEANING,
        "joint_ranges_rad": {j: [float(lo[i]), float(hi[i])] for i, j in enumerate(JOINTS)},
        "initial_posture": {"body_angle_rad": post.body_angle, "theta1_rad": post.hip, "theta2_rad": post.knee,
                            "note": "the plan starts at rest in this posture, the toe on the ground, the hip on "
                                    "the guide"},
        "gains": {"kp_Nm_per_rad": list(gains.kp), "kd_Nm_s_per_rad": list(gains.kd)},
        "envelope": _envelope(cfg),
        "motor_side": {"gear_ratio": m.gear_ratio, "torque_constant_Nm_per_A": m.torque_constant,
                       "note": "motor torque = joint torque / gear_ratio (ideal gear, no losses in the model); "
                               "current = motor torque / torque_constant; motor angle = gear_ratio x joint angle; "
                               "gains at the motor: Kp / gear_ratio^2, Kd / gear_ratio^2"},
        "plan": {"takeoff_time_s": ref.t_takeoff, "apex_time_s": ref.t_end, "apex": ref.apex,
                 "initial_cog_height_m": ref.initial_cog_height, "apex_tick": apex_tick,
                 "plan_torque_margin": m.torque_margin},
        "validity": {
            "rows_past_the_apex": f"ticks after apex_tick ({apex_tick}) hold the plan's apex posture at zero rates: "
                                  "track ends a jump at the robot's own apex, so a robot runs them only when its apex "
                                  "comes after the plan's (a late takeoff, a higher jump); this table has no landing",
            "stance_half_past_takeoff": "extrapolates the angles at the takeoff's rates (what track commands a robot "
                                        "that lifts off late); " + (
                                            "it stays within the joint ranges" if stance_out is None else
                                            f"it leaves the joint ranges at tick {stance_out}"),
            "flight_half_before_takeoff": "holds the flight's first row (the takeoff state and its rates)",
            "stance_leaves_range_tick": stance_out},
        "columns": columns(),
        "plan_phase": "0: the stance's half, 1: the flight's (the time-indexed switch at plan_flight_tick)",
        "provenance": {"config": cfg.name, "result_dir": str(rd),
                       "verified": None if verification is None else verification["passed"],
                       "verified_note": "the result folder's summary.json verdict, for its plan at the config's "
                                        f"{1.0 / config_period:g} Hz; tracked_from_this_table is this table's own",
                       "trust_level": _recorded_trust(result_dir), "jumpopt": _package_version("jumpopt"),
                       "trajectory_sha256": _sha256(rd / "trajectory.csv"),
                       "resolved_config_sha256": _sha256(rd / "resolved_config.yaml"),
                       "code_fingerprint": fingerprint([rd / "resolved_config.yaml"])},
    }
    table = ControllerTable(header, data)
    # the nominal robot tracked from this very table (its reference and gains), at its rate: its own verdict
    row = run_trial(cfg, table.reference(), None).row
    checks = nominal_checks(row, table.reference(), cfg.tracking)
    header["tracked_from_this_table"] = {
        "passed": all(c["passed"] for c in checks.values()), "outcome": row["failures"] or "success",
        "apex_height_m": row["apex_height_m"], "takeoff_time_s": row["takeoff_time_s"],
        "checks": checks, "note": "the nominal robot run by eq. (26) from this table (jumpopt.sim.trials.run_trial), "
                                  "against the plan at tracking's thresholds"}
    return cfg, table


# ------------------------------------------------------------------------------------------------
# the three forms
# ------------------------------------------------------------------------------------------------

def _number(v) -> str:
    return str(int(v)) if isinstance(v, (int, np.integer)) else repr(float(v))


def to_csv(table: ControllerTable) -> str:
    lines = [f"# {k} = {json.dumps(v)}" for k, v in table.header.items()]
    cols = table.header["columns"]
    lines.append(",".join(cols))
    lines += [",".join(_number(table.data[c][k]) for c in cols) for k in range(table.n_ticks)]
    return "\n".join(lines) + "\n"


def to_json(table: ControllerTable) -> str:
    return json.dumps({"header": table.header,
                       "ticks": {c: [int(v) if c in ("tick", "plan_phase") else float(v) for v in table.data[c]]
                                 for c in table.header["columns"]}}, indent=1) + "\n"


def _c(v: float) -> str:
    return f"{float(v):.17g}" if math.isfinite(v) else "NAN"


def to_c_header(table: ControllerTable) -> str:
    h = table.header
    n = table.n_ticks
    guard = "JUMPOPT_CONTROLLER_TABLE_H"
    prov = h["provenance"]
    def comment(text) -> str:              # nothing in a config's name or a path can end the comment
        return str(text).replace("*/", "* /")
    tr = h["tracked_from_this_table"]
    out = [f"/* The controller table of jumpopt export ({h['format']}): config {comment(repr(prov['config']))}, "
           f"result folder {comment(repr(prov['result_dir']))},",
           f"   verified (the folder's summary.json): {prov['verified']}, trust level: {comment(prov['trust_level'])}; "
           f"the nominal robot tracked from this table: {tr['outcome']}; jumpopt {prov['jumpopt']}, trajectory.csv "
           f"sha256 {prov['trajectory_sha256'][:16]}.",
           f"   Law: {comment(h['law'])}.", f"   Phase: {comment(h['plan_phase'])}; {comment(h['flight_clock'])}.",
           f"   Envelope: {comment(h['envelope']['rule'])}.",
           f"   Joints: theta1 = {comment(JOINT_MEANING['theta1'])}; theta2 = {comment(JOINT_MEANING['theta2'])}.",
           f"   Validity: {comment(h['validity']['rows_past_the_apex'])}; the stance half "
           f"{comment(h['validity']['stance_half_past_takeoff'])}.",
           "   Arrays: [tick][joint], joints in the order of JUMPOPT_JOINTS; angles rad, rates rad/s, torques Nm. */",
           f"#ifndef {guard}", f"#define {guard}", "",
           f"#define JUMPOPT_N_TICKS {n}", "#define JUMPOPT_N_JOINTS 2",
           f"#define JUMPOPT_PLAN_FLIGHT_TICK {h['plan_flight_tick']}",
           f"#define JUMPOPT_PHASE_SOURCE_PLAN {int(h['phase_source'] == 'plan')}   /* 0: contact (see the flight "
           "clock above) */",
           f"static const char *const JUMPOPT_JOINTS[2] = {{\"{JOINTS[0]}\", \"{JOINTS[1]}\"}};",
           f"static const double JUMPOPT_SAMPLE_TIME_S = {_c(h['sample_time_s'])};",
           f"static const double JUMPOPT_MEASUREMENT_DELAY_S = {_c(h['measurement_delay_s'])};",
           f"static const double JUMPOPT_KP_NM_PER_RAD[2] = "
           f"{{{', '.join(_c(v) for v in h['gains']['kp_Nm_per_rad'])}}};",
           f"static const double JUMPOPT_KD_NM_S_PER_RAD[2] = "
           f"{{{', '.join(_c(v) for v in h['gains']['kd_Nm_s_per_rad'])}}};"]
    env = h["envelope"]
    out += [f"static const double JUMPOPT_ENVELOPE_TAU_MAX_NM = {_c(env['tau_max_Nm'])};",
            f"static const double JUMPOPT_ENVELOPE_LINE_INTERCEPT_NM = {_c(env['line_intercept_Nm'])};",
            f"static const double JUMPOPT_ENVELOPE_LINE_SLOPE_NM_S_PER_RAD = {_c(env['line_slope_Nm_s_per_rad'])};",
            f"static const double JUMPOPT_GEAR_RATIO = {_c(env['gear_ratio'])};",
            "static const double JUMPOPT_TORQUE_CONSTANT_NM_PER_A = "
            f"{_c(h['motor_side']['torque_constant_Nm_per_A'])};",
            f"static const double JUMPOPT_TAKEOFF_TIME_S = {_c(h['plan']['takeoff_time_s'])};",
            f"static const double JUMPOPT_APEX_TIME_S = {_c(h['plan']['apex_time_s'])};",
            f"#define JUMPOPT_APEX_TICK {h['plan']['apex_tick']}",
            "static const double JUMPOPT_JOINT_MIN_RAD[2] = {" + ", ".join(
                _c(h["joint_ranges_rad"][j][0]) for j in JOINTS) + "};",
            "static const double JUMPOPT_JOINT_MAX_RAD[2] = {" + ", ".join(
                _c(h["joint_ranges_rad"][j][1]) for j in JOINTS) + "};",
            "static const double JUMPOPT_INITIAL_POSTURE_RAD[3] = {" + ", ".join(_c(h["initial_posture"][k]) for k in (
                "body_angle_rad", "theta1_rad", "theta2_rad")) + "};   /* body angle, theta1, theta2 */", "",
            f"static const double jumpopt_t_s[{n}] = {{{', '.join(_c(v) for v in table.data['t_s'])}}};",
            f"static const unsigned char jumpopt_plan_phase[{n}] = "
            f"{{{', '.join(str(int(v)) for v in table.data['plan_phase'])}}};"]
    for half in HALVES:
        for q, u in QUANTITIES:
            rows = zip(*(table.data[f"{half}_{j}_{q}_{u}"] for j in JOINTS))
            body = ", ".join("{" + ", ".join(_c(v) for v in r) + "}" for r in rows)
            out.append(f"static const double jumpopt_{half}_{q}_{u}[{n}][2] = {{{body}}};")
    out += ["", f"#endif /* {guard} */", ""]
    return "\n".join(out)


WRITERS = {"csv": to_csv, "json": to_json, "c-header": to_c_header}


def read_table(path) -> ControllerTable:
    """A table written by :func:`to_csv` or :func:`to_json` (by its suffix), read back exactly."""
    path = Path(path)
    text = path.read_text()
    if path.suffix == ".json":
        d = json.loads(text)
        return ControllerTable(d["header"], {c: np.asarray(v) for c, v in d["ticks"].items()})
    if path.suffix != ".csv":
        raise ValueError(f"{path}: expected a .csv or .json controller table")
    header, body = {}, []
    for line in text.splitlines():
        if line.startswith("# "):
            key, _, value = line[2:].partition(" = ")
            header[key] = json.loads(value)
        elif line:
            body.append(line.split(","))
    cols, rows = body[0], body[1:]
    data = {c: np.array([int(r[i]) if c in ("tick", "plan_phase") else float(r[i]) for r in rows])
            for i, c in enumerate(cols)}
    return ControllerTable(header, data)


# ------------------------------------------------------------------------------------------------
# the command
# ------------------------------------------------------------------------------------------------

def run_export(result_dir, out=None, force: bool = False, rate_hz: float | None = None, fmt: str = "csv",
               progress: bool = True) -> dict:
    """``jumpopt export``: the controller table of ``result_dir`` into ``out`` (default ``RESULT_DIR/export``):
    ``controller.<suffix>`` and ``export.json`` (the header, the file's name and format). Returns that."""
    if fmt not in FORMATS:
        raise ConfigError(f"--format = {fmt!r}: expected one of {', '.join(FORMATS)}")
    if rate_hz is not None and not (math.isfinite(rate_hz) and 0 < rate_hz <= MAX_RATE_HZ):
        raise ConfigError(f"--rate-hz = {rate_hz!r}: expected a rate in Hz in (0, {MAX_RATE_HZ:g}]")
    refuse_over_input(out, result_dir)
    _, table = build_table(result_dir, rate_hz)
    out = Path(out) if out else Path(result_dir) / "export"
    name = f"controller.{FORMATS[fmt]}"
    info = {"file": name, "format": fmt, **table.header}

    def write(folder: Path):
        (folder / name).write_text(WRITERS[fmt](table))
        write_json(folder / "export.json", info)
        return info
    res = write_result(out, force, write)
    if progress:
        h = table.header
        tr = h["tracked_from_this_table"]
        apex = "-" if tr["apex_height_m"] is None else f"{1e3 * tr['apex_height_m']:.1f}"
        print(f"{h['provenance']['config']}: {table.n_ticks} ticks at {h['rate_hz']:g} Hz (switch to the flight's "
              f"half at tick {h['plan_flight_tick']}); the plan's trust level {h['provenance']['trust_level']}; the "
              f"nominal robot tracked from this table: {tr['outcome']}, apex {apex} mm "
              f"({'within' if tr['passed'] else 'OUTSIDE'} tracking's thresholds)")
        print(f"  -> {out / name}, {out / 'export.json'}")
    return res


def export_status(info: dict) -> tuple[bool, str]:
    """Whether an export is one to run on a robot: the plan verified (its folder's summary.json) and the nominal
    robot tracked from the table within tracking's thresholds; with the reason when not."""
    if not info["provenance"]["verified"]:
        return False, "the plan is not verified (its summary.json): the table is written, not one to trust"
    tr = info["tracked_from_this_table"]
    if not tr["passed"]:
        bad = [k for k, c in tr["checks"].items() if not c["passed"]]
        return False, f"the nominal robot tracked from this table fails {', '.join(bad)}: the table is written, " \
                      "not one to trust"
    return True, ""
