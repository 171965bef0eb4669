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
forms back into the :class:`Reference` and :class:`Gains` that ``track`` runs, exactly (the round-trip
test: ``tests/test_export.py``).

Output: a fresh folder (default ``RESULT_DIR/export``) holding ``controller.<csv|json|h>`` and
``export.json``, written whole (``--force`` to replace it). Exit status 0, 2 on bad input.
"""

from __future__ import annotations

import dataclasses
import json
import math
from dataclasses import dataclass
from importlib.metadata import version as _package_version
from pathlib import Path

import numpy as np

from jumpopt.app.atomic_files import write_json
from jumpopt.app.provenance import fingerprint
from jumpopt.app.result_folder import write_result
from jumpopt.app.track import load_plan, plan_verification
from jumpopt.config.schema import Config, ConfigError
from jumpopt.robot.layout import JOINTS
from jumpopt.robot.model import robot_of
from jumpopt.sim.controller import Gains, Reference
from jumpopt.sim.trials import trial_gains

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
                    "a = line_intercept_Nm, b = line_slope_Nm_s_per_rad, dtheta the measured joint rate "
                    "(eqs 39-41 at the joint, torque margin tracking.controller.torque_margin)",
            "torque_margin": m.torque_margin, "gear_ratio": g}


def _recorded_trust(result_dir) -> str:
    """The trust level the result folder's ``summary.json`` records ("unknown" where it records none)."""
    try:
        level = json.loads((Path(result_dir) / "summary.json").read_text())["trust"]["level"]
    except (OSError, ValueError, KeyError, TypeError):
        return "unknown"
    return level if isinstance(level, str) else "unknown"


def build_table(result_dir, rate_hz: float | None = None) -> tuple[Config, ControllerTable]:
    """The controller table of a result folder at ``rate_hz`` (None: the config's controller period); returns
    (the config the table runs under: the folder's, with that period, and the table)."""
    cfg, plan = load_plan(result_dir)
    ctrl = cfg.tracking.controller
    if rate_hz is not None:
        cfg = dataclasses.replace(cfg, tracking=dataclasses.replace(
            cfg.tracking, controller=dataclasses.replace(ctrl, sample_time=1.0 / rate_hz)))
        ctrl = cfg.tracking.controller
    robot = robot_of(cfg.robot)
    ref = Reference.from_trajectory(plan, ctrl.sample_time, robot)
    gains = trial_gains(cfg)
    n = len(ref.t)
    switch = int(np.ceil(ref.t_takeoff / ref.sample_time - 1e-9))      # as TrackingController's "plan" source
    data = {"tick": np.arange(n), "t_s": ref.t, "plan_phase": (np.arange(n) >= switch).astype(int)}
    g = cfg.robot.motor.gear_ratio
    for half in HALVES:
        values = {"theta_ref": ref.theta[half], "dtheta_ref": ref.dtheta[half], "tau_ff": ref.tau_ff[half],
                  "tau_ff_motor": ref.tau_ff[half] / g}
        for q, u in QUANTITIES:
            for i, j in enumerate(JOINTS):
                data[f"{half}_{j}_{q}_{u}"] = np.asarray(values[q][:, i], float)
    verification = plan_verification(result_dir)
    header = {
        "format": TABLE_FORMAT,
        "sample_time_s": ref.sample_time, "rate_hz": 1.0 / ref.sample_time, "n_ticks": n,
        "measurement_delay_s": ctrl.delay, "phase_source": ctrl.phase_source, "plan_flight_tick": switch,
        "law": "tau = tau_ff[k] + Kp (theta_ref[k] - theta) + Kd (dtheta_ref[k] - dtheta) (eq. 26), theta and "
               "dtheta measured measurement_delay_s before tick k, held until tick k+1, clipped to the envelope",
        "joints": list(JOINTS),
        "gains": {"kp_Nm_per_rad": list(gains.kp), "kd_Nm_s_per_rad": list(gains.kd)},
        "envelope": _envelope(cfg),
        "plan": {"takeoff_time_s": ref.t_takeoff, "apex_time_s": ref.t_end, "apex": ref.apex,
                 "initial_cog_height_m": ref.initial_cog_height},
        "columns": columns(),
        "plan_phase": "0: the stance's half, 1: the flight's (the time-indexed switch at plan_flight_tick)",
        "provenance": {"config": cfg.name, "result_dir": str(Path(result_dir)),
                       "verified": None if verification is None else verification["passed"],
                       "trust_level": _recorded_trust(result_dir), "jumpopt": _package_version("jumpopt"),
                       "fingerprint": fingerprint([Path(result_dir) / "resolved_config.yaml"])},
    }
    return cfg, ControllerTable(header, data)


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
    out = [f"/* The controller table of jumpopt export ({h['format']}): config {prov['config']!r}, result folder "
           f"{prov['result_dir']!r},", f"   verified: {prov['verified']}, trust level: {prov['trust_level']}, "
           f"jumpopt {prov['jumpopt']}, fingerprint {prov['fingerprint']}.",
           f"   Law: {h['law']}.", f"   Envelope: {h['envelope']['rule']}.",
           "   Arrays: [tick][joint], joints in the order of JUMPOPT_JOINTS; angles rad, rates rad/s, torques Nm. */",
           f"#ifndef {guard}", f"#define {guard}", "",
           f"#define JUMPOPT_N_TICKS {n}", "#define JUMPOPT_N_JOINTS 2",
           f"#define JUMPOPT_PLAN_FLIGHT_TICK {h['plan_flight_tick']}",
           f"#define JUMPOPT_PHASE_SOURCE_PLAN {int(h['phase_source'] == 'plan')}",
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
            f"static const double JUMPOPT_GEAR_RATIO = {_c(env['gear_ratio'])};", "",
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
        print(f"{table.header['provenance']['config']}: {table.n_ticks} ticks at {table.header['rate_hz']:g} Hz "
              f"(switch to the flight's half at tick {table.header['plan_flight_tick']}), "
              f"trust level {table.header['provenance']['trust_level']}\n  -> {out / name}, {out / 'export.json'}")
    return res
