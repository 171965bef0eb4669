"""``jumpopt design``: the jump and the robot's free design quantities optimised in one NLP.

The nominal design is solved first (the config as it is, from its guesses); the co-design is then
:class:`~jumpopt.jump.problem.JumpProblem` with ``design.free`` as free static parameters, solved from the
nominal optimum (a feasible point of it: the config checks that the nominal lies inside the bounds,
so that optimum is at least as high unless IPOPT fails) and from each of the config's guesses. As
for a solve, the best optimum that passes its verification is the result; the ones that fail are
listed in the summary (``codesign_optima_failing_verification``). The optimal design is written as
``optimal_config.yaml`` (the config with those values and ``design.free`` emptied: a plain config
``jumpopt solve`` takes), which is then solved again with its design fixed, warm-started from the
co-design's optimum (``jumpopt solve optimal_config.yaml --warm-start DIR``): that height against the
co-design's is a check (``verification.max_design_resolve_change_percent``); it is also solved from
its own guesses, and that height reported (whether a plain ``jumpopt solve`` finds the optimum
unaided: the guesses are the nominal design's kind of motion and may lead elsewhere). The co-designed jump is
verified like any jump, on the robot of the optimal design.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from jumpopt.app.atomic_files import atomic_write_text, write_json
from jumpopt.app.jump_files import write_jump_files
from jumpopt.app.result_folder import write_result
from jumpopt.app.solve import jump_summary, print_summary
from jumpopt.check.metrics import spring_signals
from jumpopt.check.verify import Check, verify
from jumpopt.config.design_space import DESIGN
from jumpopt.config.schema import Config, dump_config, free_bounds, require_jump_task
from jumpopt.jump.problem import JumpProblem
from jumpopt.robot.design import with_design

#: a free quantity within this share of its range of a bound is reported as at that bound
AT_BOUND = 1e-4
#: a realisability limit within this share of its value is reported as active
ACTIVE = 1e-4


def _in_key_units(values: dict) -> dict:
    return {DESIGN[n].key: v / DESIGN[n].to_si for n, v in values.items()}


def active_limits(js, cfg: Config, bounds: dict) -> list[str]:
    """What holds the co-design's optimum: the free quantities at a bound, and the spring limits
    (``design.max_*``) the jump reaches."""
    out = []
    for n, (lb, ub) in bounds.items():
        v, span = js.design[n], max(ub - lb, 1e-12)
        if v - lb <= AT_BOUND * span:
            out.append(f"{DESIGN[n].key} at its lower bound ({lb / DESIGN[n].to_si:g})")
        elif ub - v <= AT_BOUND * span:
            out.append(f"{DESIGN[n].key} at its upper bound ({ub / DESIGN[n].to_si:g})")
    d = cfg.design
    traj = js.trajectory
    if traj.robot.has_spring:
        s = traj.at_points()                  # the NLP holds the limits at its points
        ext, force = spring_signals(traj, s["q"])
        for name, limit, value in (("design.max_spring_extension_mm", d.max_spring_extension, np.max(ext)),
                                   ("design.max_spring_force_N", d.max_spring_force, np.max(force)),
                                   ("design.max_cable_slack_mm", d.max_cable_slack, -np.min(ext))):
            if limit is not None and value >= limit * (1 - ACTIVE):
                out.append(f"{name} reached")
    return out


def optimal_config(cfg: Config, design: dict) -> Config:
    """The config of a design: its values set, ``design.free`` emptied, named "<name> (co-designed)"."""
    out = with_design(cfg, design, name=f"{cfg.name} (co-designed)")
    return dataclasses.replace(out, design=dataclasses.replace(out.design, free={}))


def design_into(folder: Path, cfg: Config, progress: bool = True, resolve: bool = True) -> dict:
    """Solve the nominal design and the co-design, verify, write the result files into ``folder``:
    summary.json (both designs, heights, gain, active limits, verification), optimal_config.yaml,
    the co-designed jump's trajectory.csv and jump.png, and nominal/ with the nominal jump's files."""
    bounds = free_bounds(cfg)
    if not bounds:
        from jumpopt.config.schema import ConfigError
        raise ConfigError(f"{cfg.source or cfg.name}: design.free = {{}}: expected at least one design quantity "
                          "to free (e.g. robot.spring.stiffness_N_per_mm: [0, 10])")
    say = print if progress else (lambda *a, **k: None)
    say(f"{cfg.name}: co-design of {', '.join(DESIGN[n].key for n in bounds)}", flush=True)
    nominal_jp = JumpProblem(cfg)
    nominal_js = nominal_jp.solve("auto")
    nominal_v = verify(nominal_js.trajectory, cfg) if nominal_js.success else None
    say(f"  nominal design: {nominal_js.status}, {nominal_js.apex_height_m * 1e3:.1f} mm, verification "
        f"{'-' if nominal_v is None else 'passed' if nominal_v.passed else 'FAILED'}", flush=True)
    jp = JumpProblem(cfg, design=bounds)
    # the co-design from the nominal optimum and from each of the config's guesses; as for a solve, the
    # best optimum whose verification fails is no result: the best that passes is taken
    found = []
    if nominal_js.success:
        found.append(("nominal optimum", jp.solve(nominal_js)))
    auto = jp.solve("auto")
    found += [(f"guess {c.guess}", c) for c in (auto, *auto.runners_up)]
    ok = sorted([(n, c) for n, c in found if c.success], key=lambda nc: nc[1].objective)
    js, start_name, verification, rejected = (ok[0][1] if ok else found[-1][1]), (ok[0][0] if ok else None), None, []
    for name, cand in ok:
        cand_cfg = optimal_config(cfg, cand.design)
        v = verify(cand.trajectory, cand_cfg)
        if v.passed:
            js, start_name, verification = cand, name, v
            break
        rejected.append({"start": name, "jump_height_m": cand.apex_height_m, "failed_checks": v.failed_checks,
                         "design": _in_key_units({n: cand.design[n] for n in bounds})})
        if verification is None:                 # none passes: the best is reported with its failed checks
            verification = v
        say(f"  co-design from the {name}: {cand.apex_height_m * 1e3:.1f} mm, verification FAILED "
            f"({', '.join(v.failed_checks)})", flush=True)
    opt_cfg = optimal_config(cfg, js.design)
    summary = jump_summary(opt_cfg, js, verification, jp, method="co-design")
    summary["codesign_start"] = start_name
    # every optimum above the nominal failed its verification: the nominal design is the best verified one
    summary["nominal_is_best_verified"] = bool(nominal_js.success and js.apex_height_m < nominal_js.apex_height_m)
    summary["codesign_optima_failing_verification"] = rejected
    gain = js.apex_height_m - nominal_js.apex_height_m
    summary.update({
        "nominal_config": cfg.name, "free": {DESIGN[n].key: [lb / DESIGN[n].to_si, ub / DESIGN[n].to_si]
                                             for n, (lb, ub) in bounds.items()},
        "nominal_design": _in_key_units({n: nominal_jp.design_values(nominal_js.collocation)[n] for n in js.design}),
        "optimal_design": _in_key_units(js.design),
        "nominal_status": nominal_js.status, "nominal_success": nominal_js.success,
        "nominal_verified": None if nominal_v is None else nominal_v.passed,
        "nominal_jump_height_m": nominal_js.apex_height_m, "height_gain_m": gain,
        "height_gain_rel": gain / nominal_js.apex_height_m,
        "active_limits": active_limits(js, cfg, bounds) if js.success else [],
    })
    if resolve and js.success:
        # optimal_config.yaml solved again with the design fixed: warm-started from the co-design's
        # optimum (what `jumpopt solve optimal_config.yaml --warm-start DIR` does: the check that the
        # config stands for this optimum), and from the config's own guesses (reported: whether a
        # plain `jumpopt solve` finds it unaided)
        fixed = JumpProblem(opt_cfg)
        again = fixed.solve(js.collocation)
        change = abs(again.apex_height_m - js.apex_height_m) / js.apex_height_m
        unaided = fixed.solve("auto")
        summary.update({"resolved_status": again.status, "resolved_jump_height_m": again.apex_height_m,
                        "resolved_height_change_rel": change,
                        "resolved_from_guesses_status": unaided.status,
                        "resolved_from_guesses_jump_height_m": unaided.apex_height_m,
                        "resolved_from_guesses_height_change_rel":
                            (unaided.apex_height_m - js.apex_height_m) / js.apex_height_m})
        th = opt_cfg.verification.max_design_resolve_change_percent / 100
        check = Check("optimal_config_resolves", change, th, bool(again.success and change <= th))
        verification.add({"resolved_height_change_rel": change}, [check])
        summary["verification"] = verification.to_dict()
        summary["verified"] = verification.passed
        summary["outcome"] = "verified" if verification.passed else "verification failed"
    write_jump_files(folder, opt_cfg, js.trajectory, summary, title=f"{opt_cfg.name}: co-design")
    atomic_write_text(folder / "optimal_config.yaml",
                      f"# the co-designed {cfg.name} (jumpopt design); solve it with jumpopt solve\n" +
                      dump_config(opt_cfg))
    nom = folder / "nominal"
    nom.mkdir()
    nominal_summary = jump_summary(cfg, nominal_js, nominal_v, nominal_jp)
    write_jump_files(nom, cfg, nominal_js.trajectory, nominal_summary, title=f"{cfg.name}: nominal design")
    write_json(folder / "summary.json", summary)
    if progress:
        print_summary(summary)
        say(f"  nominal {nominal_js.apex_height_m * 1e3:.1f} mm -> co-designed {js.apex_height_m * 1e3:.1f} mm "
            f"({100 * summary['height_gain_rel']:+.2f} %): " +
            ", ".join(f"{k} = {v:.4g}" for k, v in summary["optimal_design"].items()))
        say(f"  held by: {'; '.join(summary['active_limits']) or 'nothing at a bound (an interior optimum)'}")
    return summary


def run_design(cfg: Config, out, force: bool = False, progress: bool = True, resolve: bool = True) -> dict:
    """``jumpopt design``: :func:`design_into` a fresh result folder ``out``."""
    require_jump_task(cfg, "design")
    summary = write_result(out, force, lambda folder: design_into(Path(folder), cfg, progress, resolve))
    if progress:
        print(f"  -> {out}")
    return summary
