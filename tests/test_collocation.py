"""The generic collocation layer, through its public API, against problems with known optima."""

import math
import os
import shutil

import casadi as ca
import numpy as np
import pytest

from jumpopt.collocation import Guess, MultiPhaseProblem, Phase
from jumpopt.collocation.transcription import graded_mesh

from .helpers import load_example

SCHEMES = ["trapezoidal", "hermite-simpson", "radau-3"]
X2 = ca.SX.sym("x", 2)
U1 = ca.SX.sym("u", 1)
Z0 = ca.SX.sym("z", 0)
DOUBLE_INTEGRATOR = ca.Function("di", [X2, U1, Z0], [ca.vertcat(X2[1], U1)])
IPOPT = {"tol": 1e-10, "print_level": 0}         # options IPOPT and FATROP share
SOLVERS = ["ipopt", "fatrop"]


def _rest_guess(T, x0, x1):
    return Guess(T, np.array([0.0, 1.0]), np.array([x0, x1], float), np.zeros((2, 1)), np.zeros((2, 0)))


def _min_time_rest_to_rest(N, sch="hermite-simpson", symbolic="SX", T_guess=1.0, setup=None, codegen_dir=None,
                           linear_controls=None, solver="ipopt"):
    """x'' = u, |u| <= 1, rest at 0 to rest at 1 in minimum time; ``setup(phase)`` adds constraints.
    Returns (problem, solution)."""
    ph = Phase("p", DOUBLE_INTEGRATOR, N, (0.1, 10.0), scheme=sch, linear_controls=linear_controls)
    ph.bound_controls(-1.0, 1.0)
    if setup is not None:
        setup(ph)
    ph.add_boundary(lambda e: ca.vertcat(e.x0, e.xf - ca.vertcat(1, 0)), 0.0, 0.0)
    prob = MultiPhaseProblem(symbolic=symbolic, solver=solver)
    if codegen_dir is not None:
        prob.codegen, prob.codegen_dir = True, codegen_dir
    prob.add_phase(ph)
    prob.set_objective(lambda ends: ends[0].T)
    return prob, prob.solve([_rest_guess(T_guess, [0, 0], [1, 0])], IPOPT)


@pytest.mark.parametrize("solver", SOLVERS)
@pytest.mark.parametrize("sch", SCHEMES)
def test_min_time_double_integrator(sch, solver):
    """x'' = u, |u| <= 1, rest at 0 to rest at 1: T* = 2 (bang-bang, switch at t = 1); under IPOPT and
    under FATROP (the stage-ordered NLP)."""
    errs = []
    for N in (10, 20, 40):
        _, sol = _min_time_rest_to_rest(N, sch, solver=solver)
        assert sol.success
        errs.append(abs(sol.phases[0].T - 2.0))
        # the interpolant reproduces the boundary values and the bang-bang control
        s = sol.sample([0.0, 0.5, sol.t_end])
        assert s["x"][0] == pytest.approx([0, 0], abs=1e-8)
        assert s["x"][-1] == pytest.approx([1, 0], abs=1e-8)
        assert s["u"][1][0] == pytest.approx(1.0, abs=1e-6)
    assert errs[-1] < 2e-3
    assert errs[0] >= errs[-1] - 1e-9


@pytest.mark.parametrize("solver", SOLVERS)
@pytest.mark.parametrize("sch", SCHEMES)
def test_two_phase_min_time_with_free_switch(sch, solver):
    """Phase 1 may only accelerate (0 <= u <= 1), phase 2 only brake (-2 <= u <= 0); rest at 0 to rest at 1.

    Derivation: accelerate for t1 to v = t1 covering t1^2/2, brake at 2 for t2 = t1/2 covering
    t1^2/4; 3 t1^2 / 4 = 1 gives t1 = 2/sqrt(3), t2 = 1/sqrt(3), T* = sqrt(3).
    (Hermite-Simpson's node controls carry Simpson weight h/6, so a control jump at the switch costs
    it O(h^2) in the objective: the tolerances below are that discretisation error at N = 40.)
    """
    p1 = Phase("accelerate", DOUBLE_INTEGRATOR, 40, (0.05, 5.0), scheme=sch)
    p1.bound_controls(0.0, 1.0)
    p1.add_boundary(lambda e: e.x0, 0.0, 0.0)
    p2 = Phase("brake", DOUBLE_INTEGRATOR, 40, (0.05, 5.0), scheme=sch)
    p2.bound_controls(-2.0, 0.0)
    p2.add_boundary(lambda e: e.xf - ca.vertcat(1, 0), 0.0, 0.0)
    prob = MultiPhaseProblem(solver=solver)
    i, j = prob.add_phase(p1), prob.add_phase(p2)
    prob.link_states(i, j)
    prob.set_objective(lambda ends: ends[0].T + ends[1].T)
    sol = prob.solve([_rest_guess(1.0, [0, 0], [0.5, 1]), _rest_guess(1.0, [0.5, 1], [1, 0])], IPOPT)
    assert sol.success
    tol = 1e-6 if sch == "trapezoidal" else 5e-3
    assert sol.phases[0].T == pytest.approx(2 / math.sqrt(3), abs=tol)
    assert sol.phases[1].T == pytest.approx(1 / math.sqrt(3), abs=tol)
    assert sol.objective == pytest.approx(math.sqrt(3), abs=1e-6 if sch == "trapezoidal" else 1e-5)
    # time runs on across the switch
    assert sol.phases[1].t0 == pytest.approx(sol.phases[0].tf)


def _lq_exact():
    """x' = -x + u, x(0) = 1, min int_0^1 (x^2 + u^2) dt: J* = p(0) with p' = p^2 + 2p - 1, p(1) = 0."""
    a, b = math.sqrt(2) - 1, -1 - math.sqrt(2)
    C = a / b * math.exp(-(a - b))
    return (a - b * C) / (1 - C)


@pytest.mark.parametrize("solver", SOLVERS)
@pytest.mark.parametrize("ratio", [1.0, 4.0])
@pytest.mark.parametrize("sch,order,linear", [("trapezoidal", 2, None), ("hermite-simpson", 4, None),
                                              ("radau-2", 3, False), ("radau-3", 5, False), ("radau-3", 4, None)])
def test_observed_order_of_convergence(sch, order, ratio, linear, solver):
    """Uniform meshes, and geometric ones (last interval 4x the first) refined at a fixed grading.
    Radau's full order needs free inner controls; its default (linear controls) costs one order, and
    on the graded mesh reaches it later (observed 2.8, 3.4, 3.8 from N = 4 to 32), hence its finer meshes."""
    x = ca.SX.sym("x", 1)
    u = ca.SX.sym("u", 1)
    f = ca.Function("lq", [x, u, Z0], [-x + u])
    L = ca.Function("L", [x, u, Z0], [x ** 2 + u ** 2])
    J = _lq_exact()
    errs = []
    Ns = (8, 16, 32) if sch.startswith("radau") and linear is None else (4, 8, 16)
    for N in Ns:
        ph = Phase("p", f, N, 1.0, scheme=sch, running_cost=L, mesh=graded_mesh(N, ratio), linear_controls=linear)
        ph.add_boundary(lambda e: e.x0 - 1, 0.0, 0.0)
        prob = MultiPhaseProblem(solver=solver)
        prob.add_phase(ph)
        sol = prob.solve([Guess(1.0, np.array([0, 1.0]), np.array([[1.0], [0.0]]), np.zeros((2, 1)),
                                np.zeros((2, 0)))], IPOPT)
        assert sol.success
        errs.append(abs(sol.objective - J))
        ps = sol.phases[0]
        h = np.diff(ps.nodes)
        assert h[-1] / h[0] == pytest.approx(ratio)
        # the interpolant passes through the point values, midpoints included (non-uniform mesh)
        assert np.array([ps.sample(t)[0][0] for t in ps.t]) == pytest.approx(ps.x[:, 0], abs=1e-12)
    observed = [math.log2(errs[i] / errs[i + 1]) for i in range(len(errs) - 1)]
    assert observed[-1] == pytest.approx(order, abs=0.3), observed


def test_mx_transcription_matches_sx():
    """The MX build (phase functions kept as call nodes) solves to the same optimum as the SX one
    (free inner controls: the switch falls on a midpoint at N = 20, T* = 2 exactly)."""
    out = []
    for sym in ("SX", "MX"):
        _, sol = _min_time_rest_to_rest(20, symbolic=sym, linear_controls=False)
        assert sol.success
        out.append(sol.phases[0].T)
    assert out[0] == pytest.approx(2.0, abs=1e-6) and out[1] == pytest.approx(out[0], abs=1e-8)


def test_layout_index_maps_cover_vectors():
    ph = Phase("p", DOUBLE_INTEGRATOR, 5, (0.1, 10.0), scheme="hermite-simpson")
    ph.add_path(lambda x, u, z: x[0] + u, -5, 5)
    ph.add_path(lambda x, u, z: x[1], -3, 3, where="everywhere")
    ph.add_boundary(lambda e: e.x0, 0, 0)
    prob = MultiPhaseProblem()
    prob.add_phase(ph)
    prob.add_phase(Phase("q", DOUBLE_INTEGRATOR, 3, 1.0, scheme="trapezoidal"))
    prob.link_states(0, 1)
    prob.build()
    lay = prob.layout
    w_idx = np.concatenate([np.concatenate([p.T, p.x.ravel(), p.u.ravel(), p.z.ravel()]) for p in lay.phases])
    assert sorted(w_idx) == list(range(lay.n_w))
    g_idx = np.concatenate([np.concatenate([p.g_algebraic.ravel(), *p.g_invariant, *p.g_path, p.g_defect.ravel(),
                                            p.g_between.ravel(), p.g_boundary]) for p in lay.phases] + lay.g_linkage)
    assert sorted(g_idx) == list(range(lay.n_g))
    assert lay.phases[0].x.shape == (11, 2) and lay.phases[1].x.shape == (4, 2)
    # HS defects: 2 nd rows per interval, and (the default linear controls) nu = 1 row tying the midpoint
    assert lay.phases[0].g_defect.shape == (5, 5) and len(lay.phases[0].g_path) == 11
    assert lay.phases[0].g_between.shape == (5, 4) and lay.phases[1].g_between.shape == (3, 0)


@pytest.mark.parametrize("sch", SCHEMES)
def test_path_constraint_between_points(sch):
    """Min time 0 -> 1 at rest with |u| <= 1 and the speed v <= 0.8 held on the whole interpolant:
    accelerate 0.8 s, cruise 0.45 s, brake 0.8 s, T* = 2.05. With where="everywhere" the fine resample
    stays within the bound (to IPOPT's feasibility); held at the points only, the interpolant
    overshoots it where the arc starts (measured at N = 40: 9.7e-5 for Radau-3's default linear
    controls, more for the others). A non-affine constraint is refused."""
    overshoot = {}
    for between in (False, True):
        prob, sol = _min_time_rest_to_rest(40, sch, T_guess=2.0, setup=lambda ph, between=between: ph.add_path(
            lambda x, u, z: x[1], -np.inf, 0.8, where="everywhere" if between else "points"))
        assert sol.success
        assert sol.phases[0].T == pytest.approx(2.05, abs=2e-3)
        v = np.array([sol.sample(t)["x"][0][1] for t in np.linspace(0, sol.t_end, 4001)])
        overshoot[between] = v.max() - 0.8
    assert overshoot[True] <= 1e-7 and overshoot[False] > 5e-5, overshoot
    # a plain state bound at the points plus rows between them only (where="between"): same optimum,
    # no point rows, the interpolant inside the bound
    def range_between_only(ph):
        ph.bound_states(None, 0.8, index=1)
        ph.add_path(lambda x, u, z: x[1], -np.inf, 0.8, where="between")
    prob, sol = _min_time_rest_to_rest(40, sch, T_guess=2.0, setup=range_between_only)
    ph = prob.phases[0]
    assert sol.success and sol.phases[0].T == pytest.approx(2.05, abs=2e-3)
    assert all(len(g) == 0 for g in prob.layout.phases[0].g_path)
    v = np.array([sol.sample(t)["x"][0][1] for t in np.linspace(0, sol.t_end, 4001)])
    assert v.max() - 0.8 <= 1e-7
    with pytest.raises(ValueError, match="where = 'nowhere'"):
        ph.add_path(lambda x, u, z: x[1], -np.inf, 0.8, where="nowhere")
    with pytest.raises(ValueError, match="affine"):
        ph.add_path(lambda x, u, z: x[1] ** 2, -np.inf, 0.64, where="everywhere")


def test_dae_with_algebraic_variable():
    """x' = z with 0 = z - u (an algebraic variable), min time 0 -> 1 with |u| <= 1: T* = 1."""
    x = ca.SX.sym("x", 1)
    u = ca.SX.sym("u", 1)
    z = ca.SX.sym("z", 1)
    ph = Phase("p", ca.Function("f", [x, u, z], [z]), 10, (0.1, 5), algebraic=ca.Function("a", [x, u, z], [z - u]))
    ph.bound_controls(-1, 1)
    ph.add_boundary(lambda e: ca.vertcat(e.x0, e.xf - 1), 0, 0)
    prob = MultiPhaseProblem()
    prob.add_phase(ph)
    prob.set_objective(lambda ends: ends[0].T)
    sol = prob.solve([Guess(2.0, np.array([0, 1.0]), np.array([[0.0], [1.0]]), np.zeros((2, 1)), np.zeros((2, 1)))],
                     IPOPT)
    assert sol.success and sol.phases[0].T == pytest.approx(1.0, abs=1e-7)
    assert np.allclose(sol.phases[0].z, sol.phases[0].u)


def _tracking_problem(**phase_options):
    """Track u = t^2 on t in [0, 1] (x = t, x' = 1; cost Simpson's quadrature of (u - t^2)^2): with
    free midpoint controls the optimum takes u = t^2 at all three points of each interval (cost 0),
    the midpoint h^2/4 below the chord of its interval."""
    x = ca.SX.sym("x", 1)
    u = ca.SX.sym("u", 1)
    z = ca.SX.sym("z", 0)
    ph = Phase("p", ca.Function("f", [x, u, z], [ca.DM(1.0)]), 10, 1.0,
               running_cost=ca.Function("l", [x, u, z], [(u - x ** 2) ** 2]), **phase_options)
    ph.add_boundary(lambda e: e.x0, 0.0, 0.0)
    prob = MultiPhaseProblem()
    prob.add_phase(ph)
    sol = prob.solve([Guess(1.0, np.array([0.0, 1.0]), np.array([[0.0], [1.0]]), np.zeros((2, 1)), np.zeros((2, 0)))],
                     IPOPT)
    assert sol.success
    u = sol.phases[0].u[:, 0]
    return sol, u[1::2] - 0.5 * (u[0:-1:2] + u[2::2])        # midpoint offsets from the chord


def test_midpoint_controls_free_linear_and_weighted():
    h = 0.1
    sol, off = _tracking_problem(linear_controls=False)
    assert off == pytest.approx(-h ** 2 / 4, abs=1e-9) and sol.objective == pytest.approx(0.0, abs=1e-12)
    for opts in ({"linear_controls": True}, {}):            # Hermite-Simpson's default: linear controls
        sol, off = _tracking_problem(**opts)
        assert np.abs(off).max() < 1e-10 and sol.objective > 1e-7
    # the weight w adds w h off^2 per interval: the offset shrinks but stays (a cost, not a constraint)
    sol, off = _tracking_problem(midpoint_control_weight=0.1, linear_controls=False)
    assert np.all(off < -1e-4) and np.all(off > -h ** 2 / 4 + 1e-5)
    assert sol.objective >= 0.1 * h * np.sum(off ** 2) - 1e-12


@pytest.mark.skipif(shutil.which(os.environ.get("CC", "gcc")) is None, reason="no C compiler")
def test_compiled_nlp_matches_and_is_cached(tmp_path):
    """codegen: the MX transcription's functions compiled once into the cache, then loaded; the
    optimum is the interpreted one's."""
    def solve(codegen):
        return _min_time_rest_to_rest(20, symbolic="MX", codegen_dir=tmp_path if codegen else None)
    _, ref = solve(False)
    p1, s1 = solve(True)
    p2, s2 = solve(True)
    assert p1.codegen_info["compiled"] and not p2.codegen_info["compiled"]
    assert p1.codegen_info["library"] == p2.codegen_info["library"]
    assert len(list(tmp_path.glob("*.so"))) == 1
    for s in (s1, s2):
        assert s.success and s.phases[0].T == pytest.approx(ref.phases[0].T, abs=1e-9)
        assert np.allclose(s.w, ref.w, atol=1e-7)


@pytest.mark.parametrize("sch", SCHEMES)
def test_control_rate_cost_has_the_calculus_of_variations_optimum(sch):
    """min w int u'^2 dt with x' = u, x(0) = 0, x(1) = 1, u(0) = 0: the Euler-Lagrange equation gives
    u = 1.5 (2t - t^2) (u'' constant, natural boundary u'(1) = 0), so u(1) = 1.5 and the cost 3 w."""
    x1, u1 = ca.SX.sym("x", 1), ca.SX.sym("u", 1)
    w = 0.01
    ph = Phase("p", ca.Function("f", [x1, u1, Z0], [u1]), 40, 1.0, scheme=sch, control_rate_weight=w)
    ph.bound_at("start", "u", [0], 0.0, 0.0)
    ph.add_boundary(lambda e: ca.vertcat(e.x0, e.xf - 1), 0.0, 0.0)
    prob = MultiPhaseProblem()
    prob.add_phase(ph)
    prob.set_objective(lambda ends: 0)
    sol = prob.solve([Guess(1.0, np.array([0.0, 1.0]), np.array([[0.0], [1.0]]), np.ones((2, 1)),
                            np.zeros((2, 0)))], IPOPT)
    assert sol.success
    p = sol.phases[0]
    np.testing.assert_allclose(p.u[:, 0], 1.5 * (2 * p.t - p.t ** 2), atol=2e-3)
    assert sol.objective == pytest.approx(3 * w, rel=1e-3)


# ------------------------------------------------------------------------------------------------
# replay, Radau's first control, (x, u) dynamics
# ------------------------------------------------------------------------------------------------

def _di_problem(sch, N, u0=None, objective=None):
    """Min-time rest (0) to rest (1) of x'' = u, |u| <= 1; ``objective(ends)`` replaces T."""
    ph = Phase("p", ca.Function("di2", [X2, U1], [ca.vertcat(X2[1], U1)]), N, (0.1, 10.0), scheme=sch)
    ph.bound_controls(-1.0, 1.0)
    if u0 is not None:
        ph.bound_at("start", "u", [0], u0, u0)
    ph.add_boundary(lambda e: ca.vertcat(e.x0, e.xf - ca.vertcat(1, 0)), 0.0, 0.0)
    prob = MultiPhaseProblem()
    prob.add_phase(ph)
    prob.set_objective(objective or (lambda ends: ends[0].T))
    return prob, prob.solve([Guess(1.0, np.array([0.0, 1.0]), np.array([[0, 0], [1, 0.0]]))], IPOPT)


@pytest.mark.parametrize("sch", SCHEMES)
def test_a_boundary_condition_on_the_first_control_moves_the_optimum(sch):
    """u(0) = 0 on the min-time double integrator: the optimum must be slower than 2 s, for Radau too
    (whose first point is not collocated: its control is tied to the first collocated ones)."""
    _, free = _di_problem(sch, 10)
    _, held = _di_problem(sch, 10, u0=0.0)
    assert free.success and held.success
    assert held.phases[0].T > free.phases[0].T + 1e-3
    assert held.phases[0].u[0, 0] == pytest.approx(0.0, abs=1e-9)
    if sch.startswith("radau"):        # u(0) is on the line through the first two collocated controls
        p = held.phases[0]
        r = (p.t[1] - p.t[0]) / (p.t[2] - p.t[1])
        assert p.u[0, 0] == pytest.approx((1 + r) * p.u[1, 0] - r * p.u[2, 0], abs=1e-9)


@pytest.mark.parametrize("sch", SCHEMES)
def test_replay_measures_what_the_controls_produce(sch):
    """The switch inside an interval (N odd). Every scheme's control interpolant is piecewise linear
    between the points, so x'' = u integrates in closed form piece by piece: the replay must land there
    to the integrator's tolerance. What the scheme reports differs by its own defect, known exactly:
    the trapezoidal rule integrates v (quadratic on an interval) with the error h^2 (u_k - u_k+1) / 12
    per interval, which telescopes to h^2 (u_0 - u_N) / 12 = h^2 / 6 (second order); Hermite-Simpson and
    Radau-3 are exact for a control linear on each interval (it is: the ramp through the switch
    interval is linear), so they report the replay to round-off. The Mayer term T + x(T) (= T + 1 on
    every feasible point, the same optimum) is evaluated on the replayed end: its error is the x error."""
    prob, sol = _di_problem(sch, 41, objective=lambda ends: ends[0].T + ends[0].xf[0])
    p, r = sol.phases[0], prob.replay(sol)
    x, v = p.x[0]
    for a, b, ua, ub in zip(p.t[:-1], p.t[1:], p.u[:-1, 0], p.u[1:, 0]):
        d = b - a
        x, v = x + d * v + d * d * (2 * ua + ub) / 6, v + d * (ua + ub) / 2
    np.testing.assert_allclose(r.phases[0].x_end_replayed, [x, v], rtol=0, atol=1e-11)
    expected = np.sum(p.h ** 2 * (p.u[:-1, 0] - p.u[1:, 0])) / 12 if sch == "trapezoidal" else 0.0
    assert sch != "trapezoidal" or expected == pytest.approx((p.T / 41) ** 2 / 6, rel=1e-6)
    assert r.phases[0].x_end_replayed[0] - p.x[-1, 0] == pytest.approx(expected, abs=1e-11)
    assert r.end_state_error == pytest.approx(abs(expected), abs=1e-11)
    assert r.objective_error == pytest.approx(abs(expected), abs=1e-11)


def test_replay_of_a_dae_with_a_running_cost():
    x, u, z = ca.SX.sym("x", 1), ca.SX.sym("u", 1), ca.SX.sym("z", 1)
    ph = Phase("p", ca.Function("f", [x, u, z], [z]), 20, 1.0, algebraic=ca.Function("a", [x, u, z], [z - u - x]),
               running_cost=ca.Function("L", [x, u, z], [u ** 2]))
    ph.add_boundary(lambda e: ca.vertcat(e.x0 - 1, e.xf), 0.0, 0.0)
    prob = MultiPhaseProblem()
    prob.add_phase(ph)
    prob.set_objective(lambda ends: 0)
    sol = prob.solve([Guess(1.0, np.array([0.0, 1.0]), np.array([[1.0], [0.0]]))], IPOPT)
    r = prob.replay(sol)
    assert sol.success and r.end_state_error < 1e-5 and r.objective_error < 1e-5 * abs(sol.objective)
    assert r.phases[0].lagrange_replayed == pytest.approx(sol.objective, rel=1e-5)


def test_integral_constraint_has_its_known_optimum():
    """min int u^2 dt with x' = u, x(0) = 0, x(1) free and int x dt = 1/3: the Euler-Lagrange solution
    is u = a (1 - t) (natural boundary at t = 1) with int x = a/3, so a = 1 and the cost 1/3."""
    x1, u1 = ca.SX.sym("x", 1), ca.SX.sym("u", 1)
    ph = Phase("p", ca.Function("f", [x1, u1], [u1]), 30, 1.0, scheme="hermite-simpson",
               running_cost=ca.Function("L", [x1, u1], [u1 ** 2]))
    ph.add_integral(lambda x, u, z: x, 1.0 / 3.0, 1.0 / 3.0, name="mean position")
    ph.add_boundary(lambda e: e.x0, 0.0, 0.0)
    prob = MultiPhaseProblem()
    prob.add_phase(ph)
    prob.set_objective(lambda ends: 0)
    sol = prob.solve([Guess(1.0, np.array([0.0, 1.0]), np.array([[0.0], [0.5]]))], IPOPT)
    p = sol.phases[0]
    assert sol.success and sol.objective == pytest.approx(1.0 / 3.0, rel=1e-6)
    np.testing.assert_allclose(p.u[:, 0], 1 - p.t, atol=1e-6)
    assert len(prob.layout.phases[0].g_integral) == 1


def test_multipliers_are_kept_and_warm_start_ipopt():
    prob, sol = _di_problem("hermite-simpson", 20)
    assert sol.lam_g is not None and len(sol.lam_g) == prob.layout.n_g and len(sol.lam_x) == prob.layout.n_w
    again = prob.solve(sol, dict(IPOPT, warm_start_init_point="yes", mu_init=1e-8), multipliers=sol)
    assert again.success and again.iterations < sol.iterations
    assert again.phases[0].T == pytest.approx(sol.phases[0].T, abs=1e-8)
    with pytest.raises(ValueError, match="multipliers"):
        _di_problem("trapezoidal", 5)[0].solve(sol, IPOPT, multipliers=sol)


def test_solver_options_pass_through_and_graded_mesh():
    from jumpopt.collocation import graded_mesh
    w = graded_mesh(9, 4.0, two_sided=True)
    assert w[0] == w[-1] == 1.0 and w[4] == pytest.approx(4.0) and np.all(np.diff(w[:5]) > 0)
    assert graded_mesh(5, 3.0)[-1] == pytest.approx(3.0)
    ph = Phase("p", ca.Function("di2", [X2, U1], [ca.vertcat(X2[1], U1)]), 10, (0.1, 10.0), linear_controls=False)
    ph.bound_controls(-1.0, 1.0)
    ph.add_boundary(lambda e: ca.vertcat(e.x0, e.xf - ca.vertcat(1, 0)), 0.0, 0.0)
    prob = MultiPhaseProblem(symbolic="MX", solver_options={"expand": True})
    prob.add_phase(ph)
    prob.set_objective(lambda ends: ends[0].T)
    sol = prob.solve([Guess(1.0, np.array([0.0, 1.0]), np.array([[0, 0], [1, 0.0]]))], IPOPT)
    assert sol.success and sol.phases[0].T == pytest.approx(2.0, abs=1e-6)
    bad = MultiPhaseProblem(solver_options={"no_such_nlpsol_option": 1})   # reaches nlpsol: it says so
    bad.add_phase(ph)
    bad.set_objective(lambda ends: ends[0].T)
    with pytest.raises(RuntimeError, match="no_such_nlpsol_option"):
        bad.solve([Guess(1.0, np.array([0.0, 1.0]), np.array([[0, 0], [1, 0.0]]))], IPOPT)


def _goddard(scheme_name: str, linear: bool | None, intervals: int = 50):
    """The Goddard rocket of the COPS set (Dolan, More & Munson 2004), maximum final altitude with a
    singular thrust arc, as the classic-problems example states it: (solution, its replay)."""
    prob, sol, _ = load_example("classic_problems").goddard(intervals, scheme_name, linear)
    return sol, prob.replay(sol)


@pytest.mark.parametrize("scheme_name", ["hermite-simpson", "radau-3"])
def test_singular_arc_linear_controls_replay_what_they_report(scheme_name):
    """On the Goddard rocket's singular arc, linear inner controls give an answer whose controls,
    replayed through the ODE, reproduce the reported objective within 1e-6 (COPS: h_f = 1.01283);
    so does each scheme's default (linear controls). Free inner controls ring and report an
    objective they miss by more than 1e-4 (documented on Phase: why free inner controls, and the
    jump's weighted midpoints, are to be replayed)."""
    for linear in (True, None):
        sol, rep = _goddard(scheme_name, linear=linear)
        assert sol.success and -sol.objective == pytest.approx(1.01283, abs=2e-5)
        assert rep.objective_error < 1e-6 and rep.end_state_error < 1e-6
    free, rep_free = _goddard(scheme_name, linear=False)
    assert rep_free.objective_error > 1e-4


def test_the_stage_wise_emission_refuses_what_has_no_stage_form():
    """FATROP needs every row inside one stage: an integral constraint (a sum over all intervals) and a
    boundary row reading both ends of a phase are refused with a message naming them, not solved wrong."""
    def problem(setup):
        ph = Phase("p", DOUBLE_INTEGRATOR, 8, (0.1, 10.0), scheme="hermite-simpson")
        ph.bound_controls(-1.0, 1.0)
        setup(ph)
        prob = MultiPhaseProblem(solver="fatrop")
        prob.add_phase(ph)
        prob.set_objective(lambda ends: ends[0].T)
        return prob
    with pytest.raises(ValueError, match="integral constraints"):
        problem(lambda ph: ph.add_integral(lambda x, u, z: u ** 2, 0.0, 5.0, name="effort")).stage_nlp()
    with pytest.raises(ValueError, match="reads both ends"):
        problem(lambda ph: ph.add_boundary(lambda e: e.xf - e.x0 - ca.vertcat(1, 0), 0.0, 0.0,
                                           name="displacement")).stage_nlp()
    with pytest.raises(ValueError, match="solver 'snopt'"):
        MultiPhaseProblem(solver="snopt")


def test_fatrop_keeps_multipliers_in_the_point_layout_and_restarts_from_them():
    """Under FATROP the solution's multipliers are mapped back onto the point-ordered rows and bounds
    (the same lengths as IPOPT's, the state defects' multipliers IPOPT's), and a restart from the
    optimum with them stays there."""
    prob, sol = _di_problem("hermite-simpson", 20)
    prob_f, _ = _di_problem("hermite-simpson", 20)
    prob_f.solver = "fatrop"
    sol_f = prob_f.solve(sol, {"tol": 1e-10, "print_level": 0})
    assert sol_f.success and sol_f.phases[0].T == pytest.approx(sol.phases[0].T, abs=1e-7)
    assert len(sol_f.lam_g) == prob.layout.n_g and len(sol_f.lam_x) == prob.layout.n_w
    d = prob.layout.phases[0].g_defect[:, :4].ravel()   # the state defects (the linear-control rows' share
    # with the active control bounds is not unique on a bang-bang arc)
    assert np.abs(sol_f.lam_g[d] - sol.lam_g[d]).max() < 1e-6 * (1 + np.abs(sol.lam_g[d]).max())
    again = prob_f.solve(sol_f, {"tol": 1e-10, "print_level": 0, "mu_init": 1e-8}, multipliers=sol_f)
    assert again.success and again.phases[0].T == pytest.approx(sol_f.phases[0].T, abs=1e-8)
