"""Trust in a periodic hop (issue 32): the plan's own periodicity, the energy audit of one period, and the hop
replayed open loop from its own start state through its own touchdown and takeoff to its next apex.

The replay (:func:`replay_hop`) runs the exact model (the spring without smoothing, the stops, saturating
motors) in two legs of :class:`~jumpopt.sim.simulator.Simulator`: from the plan's apex state, the descent's
torques until the replay's **own** touchdown (the plastic impact of :meth:`~jumpopt.robot.model.Robot.impact`),
then the stance's torques on the stance's clock from that touchdown until the toe leaves the ground again (the
simulator's ``bounce`` event: here the takeoff); then from that state the flight's torques on the flight's clock
until the apex.

Gated (:func:`hop_checks`, each with its threshold of ``verification``): the plan's periodicity residual
(``max_periodicity_residual``), the audit (the motors' net work over the period equals the impact's loss plus the
change of K + U; within ``max_energy_residual_percent`` of the positive work), the replay's touchdown and takeoff
within ``max_touchdown_time_error_ms`` and ``max_takeoff_time_error_ms`` of the plan's, its impulse within
``max_impulse_error_percent`` of the touchdown momentum, and its apex within ``max_replay_height_error_percent``
of the plan's; the replay starts 20 ms before the plan's touchdown, as the landing's. Reported: the replayed apex
state against the start, and the whole period replayed from the plan's apex (:func:`replay_period`: one open-loop
hop's drift from the orbit).
"""

from __future__ import annotations

import numpy as np

from jumpopt.jump.hop import HopSolution, hop_energy
from jumpopt.robot.layout import JOINTS, Q, X


def _sampler(ps):
    def tau(t):
        return ps.sample(float(np.clip(t, ps.t0, ps.tf)))[1]
    return tau


def replay_hop(sol: HopSolution, lead: float = 0.02, rtol: float = 1e-10, atol: float = 1e-10) -> dict:
    """The hop replayed open loop (module docstring), from the plan's state ``lead`` seconds before its touchdown
    (as the landing's replay: the descent is a flight, whose open-loop errors grow from the apex; the whole
    period from the apex is :func:`replay_period`): the legs' results and the events on the plan's clock."""
    from jumpopt.robot.model import robot_of
    from jumpopt.sim.simulator import Simulator
    robot = robot_of(sol.robot.params, spring_width=0.0)
    sim = Simulator(robot, rtol=rtol, atol=atol, saturating=True)
    down, stance, up = (sol.phase(n) for n in ("descent", "stance", "flight"))
    tau_down, tau_stance, tau_up = _sampler(down), _sampler(stance), _sampler(up)
    td = {}

    t0 = max(down.t0, down.tf - lead) if lead is not None else down.t0

    def tau_of(t, phase):
        if phase == "landing":
            shift = td.setdefault("t", t0 + t) - stance.t0
            return tau_stance(t0 + t - shift)
        return tau_down(t0 + t)
    x0 = down.sample(t0)[0]
    t_max = down.tf - t0 + stance.T + 0.2
    first = sim.run_phased(tau_of, x0[X.q], x0[X.dq], t_max=t_max, land=True, start_phase="flight")

    def on_plan(t):
        return None if t is None else t0 + t
    out = {"started_s": t0, "first_leg_status": first.status, "touchdown_time_s": on_plan(first.touchdown_time),
           "impulse_N_s": None if first.impact_impulse is None else np.asarray(first.impact_impulse).tolist(),
           "impact_energy_lost_J": first.impact_energy_lost, "takeoff_time_s": None, "apex_time_s": None,
           "apex_state": None, "stop_energy_J": float(first.stop_energy)}
    if first.status != "bounce":           # the toe never left the ground again: no second flight
        return out
    xs = first.state_at(first.events["bounce"], "landing")
    t_to = on_plan(first.events["bounce"])
    out["takeoff_time_s"] = t_to

    def tau_fly(t, phase):
        return tau_up(up.t0 + t)          # the flight's clock from the replay's own takeoff
    second = sim.run_phased(tau_fly, xs[:len(Q)], xs[len(Q):], t_max=up.T + 0.2, start_phase="flight")
    out["second_leg_status"] = second.status
    out["stop_energy_J"] += float(second.stop_energy)
    if second.apex_time is not None:
        xa = second.state_at(second.apex_time)
        out.update({"apex_time_s": t_to + second.apex_time, "apex_state": xa.tolist()})
    return out


def replay_period(sol: HopSolution, **kw) -> dict:
    """The whole period replayed open loop from the plan's apex state (:func:`replay_hop` with no lead): how far
    one open-loop hop drifts from the orbit (reported, not gated: a flight's open-loop errors grow from the apex,
    the tracked hops are the closed-loop check)."""
    return replay_hop(sol, lead=None, **kw)


def _drift(rep: dict, sol: HopSolution) -> dict | None:
    """A replay's apex state against the plan's start (the orbit's closure)."""
    xa = rep["apex_state"]
    if xa is None:
        return None
    x0 = sol.phase("descent").x[0, :]
    return {"height_m": xa[Q["z_G"]] - x0[X["z_G"]],
            "joint_angles_deg": {j: float(np.rad2deg(xa[Q[j]] - x0[X[j]])) for j in JOINTS},
            "joint_rates_rad_per_s": {j: float(xa[len(Q) + Q[j]] - x0[X[f"d{j}"]]) for j in JOINTS}}


def hop_checks(sol: HopSolution, cfg) -> tuple[dict, dict]:
    """(numbers, checks): the hop's energy (:func:`~jumpopt.jump.hop.hop_energy`), the replay, and the gated
    checks of the module docstring, each {"value", "threshold", "passed"}."""
    from jumpopt.sim.trials import at_most
    v = cfg.verification
    energy = hop_energy(sol)
    rep = replay_hop(sol)
    down, stance, up = (sol.phase(n) for n in ("descent", "stance", "flight"))
    m = sol.robot.total_mass
    momentum = m * abs(float(down.x[-1, X["dz_G"]]))
    checks = {"periodicity_residual": at_most(sol.periodicity_residual(), v.max_periodicity_residual),
              "energy_residual": at_most(energy["audit_residual_rel"], v.max_energy_residual_percent / 100)}
    td, to = rep["touchdown_time_s"], rep["takeoff_time_s"]
    checks["touchdown_time_error_s"] = at_most(None if td is None else abs(td - down.tf),
                                               v.max_touchdown_time_error)
    imp = rep["impulse_N_s"]
    checks["impulse_error_per_momentum"] = at_most(
        None if imp is None else float(np.linalg.norm(np.subtract(imp, sol.impulse)) / max(momentum, 1e-9)),
        v.max_impulse_error_percent / 100)
    checks["takeoff_time_error_s"] = at_most(None if to is None else abs(to - stance.tf), v.max_takeoff_time_error)
    xa = rep["apex_state"]
    h_err = None if xa is None else abs(xa[Q["z_G"]] - sol.apex_height_m) / sol.apex_height_m
    checks["replay_apex_height_error"] = at_most(h_err, v.max_replay_height_error_percent / 100)
    rep["apex_drift"] = _drift(rep, sol)
    period = replay_period(sol)
    period["apex_drift"] = _drift(period, sol)
    numbers = {"energy": energy, "replay": rep, "period_replay": period,
               "period_replay_note": "the whole period open loop from the plan's apex: reported, not gated",
               "touchdown_momentum_N_s": momentum,
               "plan_touchdown_time_s": down.tf, "plan_takeoff_time_s": stance.tf, "period_s": sol.period_s}
    return numbers, checks
