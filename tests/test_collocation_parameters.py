"""Time and static parameters in the collocation layer, through its public API, on problems whose
optimum is known in closed form."""

import casadi as ca
import numpy as np
import pytest

from jumpopt.collocation import Guess, MultiPhaseProblem, Phase

SCHEMES = ["trapezoidal", "hermite-simpson", "radau-3"]
IPOPT = {"tol": 1e-10, "print_level": 0}
X1, X2, U1 = ca.SX.sym("x", 1), ca.SX.sym("x", 2), ca.SX.sym("u", 1)
T_SYM = ca.SX.sym("t")
P1 = ca.SX.sym("p", 1)


def _guess(T, nx):
    return Guess(T, np.array([0.0, 1.0]), np.zeros((2, nx)), np.zeros((2, 1)))


@pytest.mark.parametrize("sch", SCHEMES)
def test_a_free_static_parameter_takes_its_parametric_optimum(sch):
    """x'' = u, rest to rest over a free distance d on [0, 1]: min int u^2 + c (d - 1)^2. The energy
    of a rest-to-rest move is 12 d^2, so d* = c / (12 + c) and J* = 12 c / (12 + c)."""
    c = 12.0
    di = ca.Function("di", [X2, U1], [ca.vertcat(X2[1], U1)])
    ph = Phase("move", di, 20, 1.0, scheme=sch,
               running_cost=ca.Function("L", [X2, U1], [U1 ** 2]))
    prob = MultiPhaseProblem()
    k = prob.add_parameter("d", lb=-5, ub=5, guess=0.0)
    ph.add_boundary(lambda e: ca.vertcat(e.x0, e.xf - ca.vertcat(e.p[k], 0)), 0.0, 0.0)
    prob.add_phase(ph)
    prob.set_objective(lambda ends: c * (ends[0].p[k] - 1) ** 2)
    sol = prob.solve([_guess(1.0, 2)], IPOPT)
    assert sol.success
    d = float(sol.parameters["d"][0])
    tol = 1e-8 if sch != "trapezoidal" else 5e-3       # trapezoidal is second order in the energy
    assert d == pytest.approx(c / (12 + c), abs=tol)
    assert sol.objective == pytest.approx(12 * c / (12 + c), abs=10 * tol)
    assert sol.w[prob.layout.parameters["d"]][0] == pytest.approx(d)      # w's last block
    assert prob.layout.parameters["d"][0] == prob.layout.n_w - 1


@pytest.mark.parametrize("sch", SCHEMES)
def test_time_in_the_dynamics_is_the_problems_time_across_phases(sch):
    """x' = u + t from x(0) = 0 to x(1) = 1, min int u^2: int u dt = 1/2, so u = 1/2 and J* = 1/4.
    Split in two phases of 0.5 s each, the second phase sees t from 0.5: a phase-local time would
    give the wrong drift and another optimum."""
    f = ca.Function("f", [X1, U1, T_SYM], [U1 + T_SYM], ["x", "u", "t"], ["xdot"])
    L = ca.Function("L", [X1, U1], [U1 ** 2])
    prob = MultiPhaseProblem()
    phases = [prob.add_phase(Phase(name, f, 10, 0.5, scheme=sch, running_cost=L)) for name in ("a", "b")]
    prob.phases[0].add_boundary(lambda e: e.x0, 0.0, 0.0)
    prob.phases[1].add_boundary(lambda e: e.xf, 1.0, 1.0)
    prob.link_states(*phases)
    sol = prob.solve([_guess(0.5, 1), _guess(0.5, 1)], IPOPT)
    assert sol.success
    assert sol.objective == pytest.approx(0.25, abs=1e-8)
    np.testing.assert_allclose(np.concatenate([p.u[:, 0] for p in sol.phases]), 0.5, atol=1e-6)
    # the replay integrates the same non-autonomous ODE and lands where the solution says
    rep = prob.replay(sol)
    assert rep.end_state_error < 1e-8 and rep.objective_error < 1e-8


def test_a_path_constraint_of_time_and_parameters_makes_a_parametrised_control():
    """Controls u(t) = a + b t held by a path constraint of (u, t, p): x'' = u from rest to x = 1 at
    rest in T = 1 with min int u^2 is solved by a linear u = 6 - 12 t, so the parameters are found
    exactly (a = 6, b = -12), and a fixed parameter (lb = ub) stays where it is put."""
    di = ca.Function("di", [X2, U1], [ca.vertcat(X2[1], U1)])
    # free inner controls: with linear ones the row at each midpoint would repeat the line's (redundant)
    ph = Phase("move", di, 8, 1.0, scheme="hermite-simpson", linear_controls=False,
               running_cost=ca.Function("L", [X2, U1], [U1 ** 2]))
    prob = MultiPhaseProblem()
    ka = prob.add_parameter("a", guess=1.0, scale=10.0)
    kb = prob.add_parameter("b", guess=0.0, scale=10.0)
    kg = prob.add_parameter("gain", lb=1.0, ub=1.0)
    ph.add_path(lambda x, u, z, t, p: u - p[kg] * (p[ka] + p[kb] * t), 0.0, 0.0, name="u = a + b t")
    ph.add_boundary(lambda e: ca.vertcat(e.x0, e.xf - ca.vertcat(1, 0)), 0.0, 0.0)
    prob.add_phase(ph)
    sol = prob.solve([_guess(1.0, 2)], IPOPT)
    assert sol.success
    assert sol.parameters["a"][0] == pytest.approx(6.0, abs=1e-6)
    assert sol.parameters["b"][0] == pytest.approx(-12.0, abs=1e-6)
    assert sol.parameters["gain"][0] == 1.0
    np.testing.assert_allclose(sol.p, [6.0, -12.0, 1.0], atol=1e-6)
    # a warm start from the solution carries its parameters; an explicit value overrides them
    w0 = prob.guess_vector(sol)
    assert w0[prob.layout.parameters["a"]][0] * 10 == pytest.approx(6.0, abs=1e-6)
    w1 = prob.guess_vector(sol, parameters={"a": 2.0})
    assert w1[prob.layout.parameters["a"]][0] * 10 == pytest.approx(2.0)


def test_parameter_declarations_are_checked():
    prob = MultiPhaseProblem()
    prob.add_parameter("k", size=2)
    with pytest.raises(ValueError, match="declared twice"):
        prob.add_parameter("k")
    di = ca.Function("di", [X2, U1], [ca.vertcat(X2[1], U1)])
    ph = Phase("p", di, 4, 1.0)
    prob.add_phase(ph)
    with pytest.raises(ValueError, match="2"):
        prob.guess_vector([_guess(1.0, 2)], parameters={"k": [1.0, 2.0, 3.0]})
    with pytest.raises(ValueError, match="cannot take t"):
        ph.add_path(lambda x, u, z, t: u - t, 0.0, 0.0, where="everywhere")
    ph.add_path(lambda x, u, z, p: u ** 2 * p[0], 0.0, 0.0, where="everywhere")     # not affine in u
    with pytest.raises(ValueError, match="affine"):
        prob.build()


def test_a_speed_limit_of_a_fixed_parameter_holds_between_the_points():
    """Min time 0 -> 1 at rest, |u| <= 1, v <= v_max held on the whole interpolant with v_max a fixed
    parameter: T* = v_max + 1 / v_max (accelerate, cruise, brake); one build serves both values. (The
    default linear controls ramp each of the two switches over an interval: T within 3e-3 at N = 40.)"""
    di = ca.Function("di", [X2, U1], [ca.vertcat(X2[1], U1)])
    ph = Phase("p", di, 40, (0.1, 10.0))
    ph.bound_controls(-1.0, 1.0)
    ph.add_path(lambda x, u, z, p: x[1] - p[0], -np.inf, 0.0, where="everywhere")
    ph.add_boundary(lambda e: ca.vertcat(e.x0, e.xf - ca.vertcat(1, 0)), 0.0, 0.0)
    prob = MultiPhaseProblem()
    prob.add_parameter("v_max", guess=0.8, fixed=True)
    prob.add_phase(ph)
    prob.set_objective(lambda ends: ends[0].T)
    for v_max in (0.8, 0.5):
        sol = prob.solve([Guess(2.0, np.array([0.0, 1.0]), np.array([[0, 0], [1, 0.0]]))], IPOPT,
                         parameters={"v_max": v_max})
        assert sol.success and sol.phases[0].T == pytest.approx(v_max + 1 / v_max, abs=3e-3)
        v = np.array([sol.sample(t)["x"][0][1] for t in np.linspace(0, sol.t_end, 2001)])
        assert v.max() - v_max <= 1e-7


@pytest.mark.parametrize("sch", SCHEMES)
def test_a_free_start_time_takes_its_optimum(sch):
    """x' = t over a phase of fixed duration 1 from a free start t0 in [0, 5], x(t0) = 0:
    x(t0 + 1) = t0 + 1/2, so min (x_f - 1)^2 has t0* = 1/2 (every scheme integrates t exactly).
    The solution's times start there, and the replay agrees."""
    f = ca.Function("f", [X1, U1, ca.SX.sym("z", 0), T_SYM], [T_SYM], ["x", "u", "z", "t"], ["xdot"])
    ph = Phase("ramp", f, 10, 1.0, scheme=sch)
    ph.add_boundary(lambda e: e.x0, 0.0, 0.0)
    prob = MultiPhaseProblem()
    prob.add_phase(ph)
    prob.set_start_time(0.0, 5.0, guess=3.0)
    prob.set_objective(lambda ends: (ends[0].xf - 1) ** 2)
    sol = prob.solve([_guess(1.0, 1)], IPOPT)
    assert sol.success
    assert sol.phases[0].t0 == pytest.approx(0.5, abs=1e-7)
    assert sol.phases[0].t[0] == pytest.approx(0.5, abs=1e-7) and sol.phases[0].tf == pytest.approx(1.5, abs=1e-7)
    assert sol.w[prob.layout.t_start][0] == pytest.approx(0.5, abs=1e-7)
    assert prob.replay(sol).end_state_error < 1e-7
    # warm start from the solution carries its start time
    assert prob.guess_vector(sol)[prob.layout.t_start][0] == pytest.approx(0.5, abs=1e-7)
    with pytest.raises(ValueError, match="lb <= ub"):
        prob.set_start_time(1.0, 0.0)


@pytest.mark.parametrize("sch", SCHEMES)
def test_a_boundary_constraint_over_three_phases(sch):
    """Three unit phases of x' = u, x continuous, x(0) = 0, min sum int u^2, and one constraint on
    the ends of all three: x(1) + x(2) + x(3) = 6. Constant controls per phase are optimal, cost
    a^2 + (b - a)^2 + (c - b)^2 under a + b + c = 6: (a, b, c) = (9, 15, 18) / 7, J* = 18 / 7."""
    f = ca.Function("f", [X1, U1], [U1])
    L = ca.Function("L", [X1, U1], [U1 ** 2])
    prob = MultiPhaseProblem()
    for i in range(3):
        ph = Phase(f"p{i}", f, 6, 1.0, scheme=sch, running_cost=L)
        if i == 0:
            ph.add_boundary(lambda e: e.x0, 0.0, 0.0)
        prob.add_phase(ph)
    prob.link_states(0, 1)
    prob.link_states(1, 2)
    prob.add_boundary([2, 0, 1], lambda e: e[0].xf + e[1].xf + e[2].xf, 6.0, 6.0, name="sum of ends")
    prob.set_objective(lambda ends: 0)
    sol = prob.solve([_guess(1.0, 1)] * 3, IPOPT)
    assert sol.success
    ends = [sol.phases[i].x[-1, 0] for i in range(3)]
    assert ends == pytest.approx([9 / 7, 15 / 7, 18 / 7], abs=1e-7)
    assert sol.objective == pytest.approx(18 / 7, abs=1e-7)
    assert len(prob.layout.g_multiphase) == 1 and prob.layout.g_multiphase[0].size == 1


def test_fixed_parameters_change_between_solves_without_a_rebuild():
    """A fixed parameter is CasADi's NLP parameter: x'' = u, rest to rest over a distance d (fixed)
    in T = 1, min int u^2 + (a - d)^2 with a free parameter a declared first: J* = 12 d^2, a* = d,
    for each d, with one NLP and one solver (no rebuild, no new solver)."""
    di = ca.Function("di", [X2, U1], [ca.vertcat(X2[1], U1)])
    ph = Phase("move", di, 10, 1.0, running_cost=ca.Function("L", [X2, U1], [U1 ** 2]))
    prob = MultiPhaseProblem()
    ka = prob.add_parameter("a", guess=0.0)
    kd = prob.add_parameter("d", guess=1.0, fixed=True)
    ph.add_boundary(lambda e: ca.vertcat(e.x0, e.xf - ca.vertcat(e.p[kd], 0)), 0.0, 0.0)
    prob.add_phase(ph)
    prob.set_objective(lambda ends: (ends[0].p[ka] - ends[0].p[kd]) ** 2)
    solvers = set()
    for d in (0.5, 1.0, 2.0):
        sol = prob.solve([_guess(1.0, 2)], IPOPT, parameters={"d": d})
        solvers.add(id(prob._solver))
        assert sol.success and sol.objective == pytest.approx(12 * d ** 2, rel=1e-8)
        assert sol.parameters["a"][0] == pytest.approx(d, abs=1e-8) and sol.parameters["d"][0] == d
        assert sol.p == pytest.approx([d, d], abs=1e-8)               # the column p: declaration order
        assert prob.replay(sol).end_state_error < 1e-8
    assert len(solvers) == 1 and "p" in prob._nlp and prob._nlp["p"].shape[0] == 1
    assert prob.layout.fixed_parameters["d"].tolist() == [0] and len(prob.layout.p) == 1
    assert prob.solve([_guess(1.0, 2)], IPOPT).parameters["d"][0] == 1.0    # the declared value
    with pytest.raises(ValueError, match="entries"):
        prob.solve([_guess(1.0, 2)], IPOPT, parameters={"d": [1.0, 2.0]})


def test_one_compiled_library_serves_every_value_of_a_fixed_parameter(tmp_path):
    """With ``codegen`` (MX), the fixed parameter is an input of the compiled library: two values,
    one compile, each optimum right (J* = 12 d^2)."""
    import os
    import shutil
    if shutil.which(os.environ.get("CC", "gcc")) is None:
        pytest.skip("no C compiler")
    di = ca.Function("di", [X2, U1], [ca.vertcat(X2[1], U1)])
    ph = Phase("move", di, 10, 1.0, running_cost=ca.Function("L", [X2, U1], [U1 ** 2]))
    prob = MultiPhaseProblem(symbolic="MX")
    kd = prob.add_parameter("d", guess=1.0, fixed=True)
    ph.add_boundary(lambda e: ca.vertcat(e.x0, e.xf - ca.vertcat(e.p[kd], 0)), 0.0, 0.0)
    prob.add_phase(ph)
    prob.set_objective(lambda ends: 0)
    prob.codegen, prob.codegen_dir = True, tmp_path
    libs = set()
    for d in (0.5, 2.0):
        sol = prob.solve([_guess(1.0, 2)], IPOPT, parameters={"d": d})
        assert sol.success and sol.objective == pytest.approx(12 * d ** 2, rel=1e-8)
        libs.add(prob.codegen_info["library"])
    assert len(libs) == 1 and len(list(tmp_path.glob("*.so"))) == 1


@pytest.mark.parametrize("sch", SCHEMES)
def test_a_running_cost_of_time_has_its_pointwise_optimum(sch):
    """x' = u, x(0) = 0, x(1) free, min int_0^1 (u^2 - 2 t u) dt: the integrand is smallest at u = t
    point by point, so u* = t and J* = -int t^2 dt = -1/3 (split over two phases: the second sees
    t from 0.5). The trapezoidal quadrature of t^2 is 1/3 + h^2/6 (exact here, h = 1/16); the
    others integrate it exactly."""
    f = ca.Function("f", [X1, U1], [U1])
    L = ca.Function("L", [X1, U1, T_SYM], [U1 ** 2 - 2 * T_SYM * U1], ["x", "u", "t"], ["L"])
    prob = MultiPhaseProblem()
    phases = [prob.add_phase(Phase(name, f, 8, 0.5, scheme=sch, running_cost=L)) for name in ("a", "b")]
    prob.phases[0].add_boundary(lambda e: e.x0, 0.0, 0.0)
    prob.link_states(*phases)
    sol = prob.solve([_guess(0.5, 1), _guess(0.5, 1)], IPOPT)
    h = 1.0 / 16
    J = -(1.0 / 3.0 + (h ** 2 / 6 if sch == "trapezoidal" else 0.0))
    assert sol.success and sol.objective == pytest.approx(J, abs=1e-9)
    for p in sol.phases:
        np.testing.assert_allclose(p.u[:, 0], p.t, atol=1e-8)
    # the replay integrates the cost exactly: it sees the trapezoidal quadrature's error, nothing else
    assert prob.replay(sol).objective_error == pytest.approx(abs(J + 1.0 / 3.0) if sch == "trapezoidal" else 0.0,
                                                             abs=1e-8)
