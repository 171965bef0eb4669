"""Events between phases (MultiPhaseProblem.add_event) and epigraph variables over a phase's points
(MultiPhaseProblem.add_epigraph), through the public API, on problems whose optimum is known in
closed form (or, where the discretisation decides it, the discrete optimum derived by hand)."""

import math

import casadi as ca
import numpy as np
import pytest

from jumpopt.collocation import Guess, MultiPhaseProblem, Phase

IPOPT = {"tol": 1e-10, "print_level": 0}         # options IPOPT and FATROP share
SOLVERS = ["ipopt", "fatrop"]
X2, X4, U0, U1, U2 = (ca.SX.sym("x", 2), ca.SX.sym("x", 4), ca.SX.sym("u", 0), ca.SX.sym("u", 1),
                      ca.SX.sym("u", 2))
DOUBLE_INTEGRATOR = ca.Function("di", [X2, U1], [ca.vertcat(X2[1], U1)])

# ------------------------------------------------------------------------------------------------
# a point mass lands with a plastic impact
# ------------------------------------------------------------------------------------------------
M, G, VX0, H_MIN, H_MAX, T_STANCE = 2.0, 9.81, 1.5, 0.2, 1.0, 0.2


def _landing(mu, sch="hermite-simpson", solver="ipopt", h_max=H_MAX, by_hand=False):
    """A planar point mass (x, z, vx, vz) falls from rest height h in [h_min, h_max] with vx = vx0 to
    touchdown (z = 0, vz <= 0); a sticking plastic impact with impulse L: m (v+ - v-) = L, v+ = 0,
    L_z >= 0, |L_x| <= mu L_z; then a stance whose ground force f (f_z >= 0) keeps it at rest (cost
    int |f / (m g) - e_z|^2, zero at rest). Objective: min L_z. ``by_hand``: the event written as a
    parameter and a linkage (what add_event is said to be). Returns (problem, event rows)."""
    flight = Phase("flight", ca.Function("ballistic", [X4, U0], [ca.vertcat(X4[2], X4[3], 0, -G)]), 10,
                   (0.05, 2.0), scheme=sch)
    flight.bound_at("start", "x", [0, 1, 2, 3], [0.0, H_MIN, VX0, 0.0], [0.0, h_max, VX0, 0.0])
    flight.bound_at("end", "x", [1, 3], [0.0, -np.inf], [0.0, 0.0])
    stance = Phase("stance", ca.Function("ground", [X4, U2], [ca.vertcat(X4[2], X4[3], U2[0] / M, U2[1] / M - G)]),
                   6, T_STANCE, scheme=sch,
                   running_cost=ca.Function("rest", [X4, U2], [U2[0] ** 2 + (U2[1] - M * G) ** 2 / (M * G) ** 2]))
    stance.bound_controls([-np.inf, 0.0], [np.inf, np.inf])
    prob = MultiPhaseProblem(solver=solver)
    i, j = prob.add_phase(flight), prob.add_phase(stance)
    prob.link_states(i, j, index=slice(0, 2))             # the position is continuous, the velocity jumps

    def impact(a, b, lam):
        return ca.vertcat(M * (b.x0[2:4] - a.xf[2:4]) - lam, b.x0[2:4], lam[0] - mu * lam[1], -lam[0] - mu * lam[1])
    lb, ub = [0.0] * 4 + [-np.inf] * 2, 0.0
    if by_hand:
        k = prob.add_parameter("impulse", 2, [-np.inf, 0.0], None, scale=5.0)
        prob.link(i, j, lambda a, b: impact(a, b, a.p[k]), lb, ub)
    else:
        k = prob.add_event(i, j, "impulse", 2, impact, lb, ub, var_lb=[-np.inf, 0.0], scale=5.0)
    prob.set_objective(lambda ends: ends[0].p[k][1])
    return prob


def _landing_guess(h0=0.5):
    T0 = math.sqrt(2 * h0 / G)
    fall = Guess(T0, np.array([0.0, 1.0]), np.array([[0.0, h0, VX0, 0.0], [VX0 * T0, 0.0, VX0, -G * T0]]))
    rest = Guess(T_STANCE, np.array([0.0, 1.0]), np.array([[VX0 * T0, 0.0, 0.0, 0.0]] * 2),
                 np.array([[0.0, M * G]] * 2))
    return [fall, rest]


@pytest.mark.parametrize("solver", SOLVERS)
@pytest.mark.parametrize("sch", ["trapezoidal", "hermite-simpson"])
@pytest.mark.parametrize("mu", [1.0, 0.5])
def test_a_plastic_impact_of_a_point_mass_takes_the_least_normal_impulse(mu, sch, solver):
    """Falling from rest height h, the mass lands with v- = (vx0, -sqrt(2 g h)); a sticking impact
    needs L = -m v- = (-m vx0, m sqrt(2 g h)), so min L_z takes the lowest h the friction cone
    |L_x| <= mu L_z allows: h* = max(h_min, (vx0 / mu)^2 / (2 g)). At mu = 1 the cone is slack
    (vx0 / sqrt(2 g h_min) = 0.76 < 1): h* = h_min; at mu = 0.5 it binds: h* = 0.459 > h_min and
    L_z = m vx0 / mu. The impact dissipates the kinetic energy 1/2 m (vx0^2 + 2 g h*); the stance then
    holds the mass at rest where it landed with f = (0, m g). The ballistic flight (v linear, x
    quadratic in t) is integrated exactly by both schemes, so the discrete optimum is this one."""
    prob = _landing(mu, sch, solver)
    sol = prob.solve(_landing_guess(), IPOPT)
    assert sol.success, sol.status
    h = max(H_MIN, (VX0 / mu) ** 2 / (2 * G))
    lam = sol.parameters["impulse"]
    assert lam[0] == pytest.approx(-M * VX0, rel=1e-6)
    assert lam[1] == pytest.approx(M * math.sqrt(2 * G * h), rel=1e-6)
    if mu == 0.5:
        assert lam[1] == pytest.approx(M * VX0 / mu, rel=1e-6)        # the cone binds
    assert sol.objective == pytest.approx(M * math.sqrt(2 * G * h), rel=1e-6)
    fl, st = sol.phases
    assert fl.x[0, 1] == pytest.approx(h, rel=1e-6)
    assert fl.T == pytest.approx(math.sqrt(2 * h / G), rel=1e-6)
    v_minus, v_plus = fl.x[-1, 2:4], st.x[0, 2:4]
    lost = 0.5 * M * (v_minus @ v_minus - v_plus @ v_plus)
    assert lost == pytest.approx(0.5 * M * (VX0 ** 2 + 2 * G * h), rel=1e-6)
    np.testing.assert_allclose(st.x, np.tile([VX0 * math.sqrt(2 * h / G), 0.0, 0.0, 0.0], (len(st.t), 1)),
                               atol=1e-7)
    np.testing.assert_allclose(st.u, np.tile([0.0, M * G], (len(st.t), 1)), atol=1e-6)


def test_a_sticking_impact_outside_the_friction_cone_is_infeasible():
    """With mu = 0.5 a sticking impact needs h >= (vx0 / mu)^2 / (2 g) = 0.459: below h_max = 0.3 no
    height allows it, and IPOPT says the problem is infeasible (rather than landing anyway)."""
    assert (VX0 / 0.5) ** 2 / (2 * G) > 0.3
    sol = _landing(0.5, h_max=0.3).solve(_landing_guess(0.25), IPOPT)
    assert not sol.success and sol.status == "Infeasible_Problem_Detected"


def test_an_event_is_a_parameter_block_and_a_linkage_in_the_layout():
    """add_event adds the impulse as w's last free-parameter block and its rows as one linkage,
    ``layout.g_event[name]``, among the linkages after every phase's rows, as documented: the same NLP
    (same size, same f and g at a random point) as the parameter and linkage written by hand. At the
    optimum those rows hold the impact's equations."""
    prob, hand = _landing(1.0), _landing(1.0, by_hand=True)
    prob.build()
    hand.build()
    lay = prob.layout
    assert (lay.n_w, lay.n_g) == (hand.layout.n_w, hand.layout.n_g)
    rng = np.random.default_rng(0)
    w = rng.normal(size=lay.n_w)
    for a, b in zip(ca.Function("a", [prob._nlp["x"]], [prob._nlp["f"], prob._nlp["g"]])(w),
                    ca.Function("b", [hand._nlp["x"]], [hand._nlp["f"], hand._nlp["g"]])(w)):
        np.testing.assert_array_equal(np.asarray(a), np.asarray(b))
    np.testing.assert_array_equal(prob.lbg, hand.lbg)
    np.testing.assert_array_equal(prob.ubw, hand.ubw)
    rows = lay.g_event["impulse"]
    assert len(lay.g_linkage) == 2 and rows is lay.g_linkage[1] and len(rows) == 6
    last_phase_row = max(int(np.max(np.concatenate([np.ravel(a) for a in (p.g_defect, p.g_boundary, *p.g_path)])))
                         for p in lay.phases)
    assert rows.tolist() == list(range(last_phase_row + 3, last_phase_row + 9))   # after the 2 continuity rows
    assert lay.parameters["impulse"].tolist() == [lay.n_w - 2, lay.n_w - 1]
    sol = prob.solve(_landing_guess(), IPOPT)
    g = np.asarray(ca.Function("g", [prob._nlp["x"]], [prob._nlp["g"]])(sol.w)).ravel()
    lam = sol.parameters["impulse"]
    v_minus, v_plus = sol.phases[0].x[-1, 2:4], sol.phases[1].x[0, 2:4]
    np.testing.assert_allclose(g[rows], np.concatenate([M * (v_plus - v_minus) - lam, v_plus,
                                                        [lam[0] - lam[1], -lam[0] - lam[1]]]), atol=1e-12)
    assert np.abs(g[rows[:4]]).max() < 1e-8
    # a warm start carries the event's variables by name; an explicit value overrides them
    assert prob.guess_vector(sol)[lay.parameters["impulse"]] * 5.0 == pytest.approx(lam)
    assert prob.guess_vector(sol, parameters={"impulse": [1.0, 2.0]})[lay.parameters["impulse"]] * 5.0 == \
        pytest.approx([1.0, 2.0])


def test_events_and_epigraphs_are_checked():
    prob = _landing(1.0)
    with pytest.raises(ValueError, match="declared twice"):
        prob.add_event(0, 1, "impulse", 1, lambda a, b, v: v, 0.0, 0.0)
    with pytest.raises(ValueError, match="phases 0 and 5"):
        prob.add_event(0, 5, "other", 1, lambda a, b, v: v, 0.0, 0.0)
    with pytest.raises(ValueError, match="not a phase"):
        prob.add_epigraph("peak", 7, lambda x, u, z: u[1])
    with pytest.raises(ValueError, match="not a phase"):
        prob.add_epigraph("peak", Phase("alone", DOUBLE_INTEGRATOR, 2, 1.0), lambda x, u, z: u)
    prob.add_epigraph("peak", 1, lambda x, u, z: u[1])
    with pytest.raises(ValueError, match="declared twice"):
        prob.add_epigraph("peak", 1, lambda x, u, z: u[1])
    with pytest.raises(ValueError, match="cannot take t"):
        prob.add_epigraph("late", 1, lambda x, u, z, t: u[1] * t, where="everywhere")
    prob.add_epigraph("square", 1, lambda x, u, z: u[1] ** 2, where="everywhere")      # not affine in u
    with pytest.raises(ValueError, match="affine"):
        prob.build()
    # an event between phases that are not consecutive has no stage form
    far = MultiPhaseProblem(solver="fatrop")
    for name in "abc":
        far.add_phase(Phase(name, DOUBLE_INTEGRATOR, 2, 1.0))
    far.link_states(0, 1)
    far.add_event(0, 2, "jump", 1, lambda a, b, v: b.x0[1] - a.xf[1] - v, 0.0, 0.0)
    with pytest.raises(ValueError, match="phases 0 and 2 \\(event jump\\)"):
        far.stage_nlp()


def test_without_events_or_epigraphs_the_nlp_is_the_plain_transcription():
    """The default path gains nothing: two phases and a linkage have the sizes the layout formula
    gives (T and P (nx + nu) per phase; point, defect, boundary and linkage rows), no event rows."""
    p1 = Phase("a", DOUBLE_INTEGRATOR, 5, (0.1, 2.0))
    p1.add_boundary(lambda e: e.x0, 0.0, 0.0)
    p2 = Phase("b", DOUBLE_INTEGRATOR, 4, 1.0, scheme="trapezoidal")
    prob = MultiPhaseProblem()
    prob.add_phase(p1)
    prob.add_phase(p2)
    prob.link_states(0, 1)
    prob.build()
    lay = prob.layout
    P1, P2 = 2 * 5 + 1, 4 + 1
    assert lay.n_w == (1 + 3 * P1) + (1 + 3 * P2)
    # HS: 2 nd + 1 linear-control row per interval; trapezoidal: nd; a 2-row boundary and a 2-row linkage
    assert lay.n_g == 5 * (2 * 2 + 1) + 2 + 4 * 2 + 2
    assert lay.g_event == {} and lay.p.size == 0 and prob.events == {} and prob.epigraphs == {}


# ------------------------------------------------------------------------------------------------
# epigraphs
# ------------------------------------------------------------------------------------------------
def _peak_control(sch, N, solver="ipopt", by_hand=False):
    """x'' = u, rest at 0 to rest at 1 in T = 1, min s with -s <= u <= s at the points (the epigraph
    of [u, -u]). ``by_hand``: the same as a parameter and a path constraint."""
    ph = Phase("move", DOUBLE_INTEGRATOR, N, 1.0, scheme=sch)
    ph.add_boundary(lambda e: ca.vertcat(e.x0, e.xf - ca.vertcat(1, 0)), 0.0, 0.0)
    prob = MultiPhaseProblem(solver=solver)
    prob.add_phase(ph)
    if by_hand:
        k = prob.add_parameter("peak", 1, 0.0, np.inf, guess=0.0, scale=4.0)
        ph.add_path(lambda x, u, z, p: ca.vertcat(u, -u) - p[k], -np.inf, 0.0, name="peak")
    else:
        k = prob.add_epigraph("peak", 0, lambda x, u, z: ca.vertcat(u, -u), scale=4.0)
    prob.set_objective(lambda ends: ends[0].p[k])
    return prob


@pytest.mark.parametrize("solver", SOLVERS)
@pytest.mark.parametrize("sch,N,c", [("hermite-simpson", 21, 1 / 12), ("hermite-simpson", 20, 1 / 3),
                                     ("trapezoidal", 21, 1 / 4), ("trapezoidal", 20, 1 / 2)])
def test_the_epigraph_of_the_peak_control_is_the_discrete_bang_bang(sch, N, c, solver):
    """min max |u| for x'' = u rest to rest over 1 in T = 1: continuously bang-bang, u = 4 then -4.

    The discrete optimum, derived (h = 1/N, nodes t_k): both schemes' controls are linear between the
    nodes (Hermite-Simpson's midpoint on the line), v(t_k) is then exact and x(1) = int (1 - t) u dt
    exactly for Hermite-Simpson (its cubic is exact for a linear u), and that plus h^2 (u_N - u_0) / 12
    for the trapezoidal sum of v. x(1) = 1 and v(1) = sum_k w_k u_k = 0 are linear in the node
    controls, so with the multiplier 1/2 of v(1) = 0 the node coefficient of x(1) - v(1) / 2 is
    h (1/2 - t_k) inside, h/4 - h^2/6 (HS) or h/4 - h^2/4 (trapezoidal) at t = 0 and the negative of
    that at t = 1: maximising x(1) over |u_k| <= s puts u_k = s sign(1/2 - t_k) (u = 0 at a node on
    t = 1/2, for even N), which meets v(1) = 0 by symmetry, so it is optimal. Integrating that ramp
    (over one interval across t = 1/2 for odd N, over two for even N): x(1) = s (1/4 - c h^2) with
    c = 1/12 (HS, odd N), 1/3 (HS, even), 1/4 (trapezoidal, odd), 1/2 (trapezoidal, even); the peak
    is s* = 1 / (1/4 - c h^2) -> 4 (4.0030 for HS at N = 21)."""
    h = 1.0 / N
    s_star = 1 / (0.25 - c * h * h)
    sol = _peak_control(sch, N, solver).solve([Guess(1.0, np.array([0.0, 1.0]), np.array([[0, 0], [1, 0.0]]))],
                                              IPOPT)
    assert sol.success, sol.status
    assert sol.parameters["peak"][0] == pytest.approx(s_star, rel=1e-8)
    assert sol.objective == pytest.approx(s_star, rel=1e-8)
    ps = sol.phases[0]
    nodes = ps.u[::2 if sch == "hermite-simpson" else 1, 0]
    np.testing.assert_allclose(nodes, s_star * np.sign(N - 2 * np.arange(N + 1)), atol=1e-6)   # sign(1/2 - t_k)
    assert s_star > 4.0                       # the discrete peak is above the continuous one


def test_an_epigraph_is_a_parameter_and_a_path_constraint():
    """add_epigraph builds the same NLP as a parameter and the path constraint fn - s <= 0 written by
    hand (same f and g at a random point, same bounds); its rows are the phase's path rows."""
    a, b = _peak_control("hermite-simpson", 5), _peak_control("hermite-simpson", 5, by_hand=True)
    a.build()
    b.build()
    assert (a.layout.n_w, a.layout.n_g) == (b.layout.n_w, b.layout.n_g)
    w = np.random.default_rng(1).normal(size=a.layout.n_w)
    for x, y in zip(ca.Function("a", [a._nlp["x"]], [a._nlp["f"], a._nlp["g"]])(w),
                    ca.Function("b", [b._nlp["x"]], [b._nlp["f"], b._nlp["g"]])(w)):
        np.testing.assert_array_equal(np.asarray(x), np.asarray(y))
    for v in ("lbg", "ubg", "lbw", "ubw"):
        np.testing.assert_array_equal(getattr(a, v), getattr(b, v))
    assert [len(r) for r in a.layout.phases[0].g_path] == [2] * 11
    assert a.epigraphs["peak"][0] == 0 and a.epigraphs["peak"][1] is a.phases[0].path[-1]


def _peak_position(where):
    """x'' = u, u in [-3, 3], from x = 0 at speed 1 for T = 1 (free end): min the peak of x. Any control
    keeps x(t) >= q(t) = t - 3 t^2 / 2, so the peak is 1/6, at t = 1/3 (u = -3 throughout)."""
    ph = Phase("rise", DOUBLE_INTEGRATOR, 4, 1.0)
    ph.bound_controls(-3.0, 3.0)
    ph.add_boundary(lambda e: e.x0 - ca.vertcat(0, 1), 0.0, 0.0)
    prob = MultiPhaseProblem()
    prob.add_phase(ph)
    k = prob.add_epigraph("top", 0, lambda x, u, z: x[0], where=where, lb=-np.inf)
    prob.set_objective(lambda ends: ends[0].p[k])
    # IPOPT relaxes bounds by 1e-8 (bound_relax_factor), which would move s below q(3/8) by that much
    sol = prob.solve([Guess(1.0, np.array([0.0, 1.0]), np.array([[0, 1], [0, -2.0]]))],
                     {**IPOPT, "bound_relax_factor": 0.0})
    assert sol.success, sol.status
    ts = np.append(np.linspace(0.0, 1.0, 4001), 1 / 3)
    return prob, sol, max(float(sol.sample(t)["x"][0][0]) for t in ts)


def test_an_epigraph_held_everywhere_bounds_the_interpolant_between_the_points():
    """Hermite-Simpson, N = 4 (points every 1/8): t = 1/3 is no point. Held at the points, the peak is
    the largest q(t_k) = q(3/8) = 0.1640625 exactly (u = -3 attains the lower bound q at every point),
    below the interpolant's own peak (>= 1/6, it is the exact solution for the piecewise-linear u).
    Held everywhere (on the Bernstein control points of each half interval), s bounds the whole
    interpolant, so s >= 1/6; u = -3 is feasible there with s the largest control point of q's
    halves, which bounds s* from above (0.16927, on [1/4, 3/8])."""
    def q(t):
        return t - 1.5 * t * t

    _, sol, top = _peak_position("points")
    assert sol.parameters["top"][0] == pytest.approx(q(3 / 8), abs=1e-8)
    assert top >= 1 / 6 - 1e-9 and top > sol.parameters["top"][0] + 2e-3         # the peak escapes
    prob, sol, top = _peak_position("everywhere")
    halves = np.linspace(0.0, 1.0, 9)
    ctrl = [[q(a) + (b - a) / 3 * (1 - 3 * a), q(b) - (b - a) / 3 * (1 - 3 * b)] for a, b in zip(halves, halves[1:])]
    s_upper = max(max(c) for c in ctrl)
    assert s_upper == pytest.approx(q(3 / 8) + (1 / 8) / 3 * (1 - 9 / 8) * -1, abs=1e-15)
    s = sol.parameters["top"][0]
    assert 1 / 6 - 1e-9 <= s <= s_upper + 1e-9
    assert top <= s + 1e-9
    assert prob.layout.phases[0].g_between.shape == (4, 4)          # 4 inner control points per interval


# ------------------------------------------------------------------------------------------------
# a rate cost (Phase.add_rate_cost): the integral of |de/dt|^2 by the points' differences
# ------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("solver", SOLVERS)
@pytest.mark.parametrize("sch", ["hermite-simpson", "trapezoidal"])
def test_a_rate_cost_of_an_algebraic_quantity_is_least_on_a_straight_line(sch, solver):
    """x' = u from x(0) = 0 to x(T) = 1, T = 2, on a graded mesh; z = 3 x (an algebraic variable); cost
    int |dz/dt|^2 dt as sum |z_i+1 - z_i|^2 / dt_i. By Cauchy-Schwarz the sum is at least
    (sum dz)^2 / sum dt = 9 / T, with equality for dz proportional to dt: z (and x) straight in t, which
    the scheme holds exactly (u constant). So the optimum is 4.5, x(t) = t / 2."""
    X1, U1_, Z1 = ca.SX.sym("x"), ca.SX.sym("u"), ca.SX.sym("z")
    ph = Phase("line", ca.Function("f", [X1, U1_, Z1], [U1_]), 7, 2.0, scheme=sch,
               algebraic=ca.Function("a", [X1, U1_, Z1], [Z1 - 3 * X1]), mesh=np.linspace(1.0, 3.0, 7))
    ph.bound_at("start", "x", [0], 0.0, 0.0)
    ph.bound_at("end", "x", [0], 1.0, 1.0)
    ph.add_rate_cost(lambda x, u, z: z, 1.0, name="dz/dt")
    prob = MultiPhaseProblem(solver=solver)
    prob.add_phase(ph)
    prob.set_objective(lambda ends: 0.0)
    sol = prob.solve([Guess(2.0, np.array([0.0, 1.0]), np.array([[0.0], [1.0]]), np.array([[0.3], [0.3]]),
                            np.array([[0.0], [3.0]]))], IPOPT)
    assert sol.success, sol.status
    assert sol.objective == pytest.approx(9 / 2.0, rel=1e-8)
    ps = sol.phases[0]
    np.testing.assert_allclose(ps.x[:, 0], ps.t / 2.0, atol=1e-7)
    np.testing.assert_allclose(ps.z[:, 0], 3 * ps.t / 2.0, atol=1e-7)


def test_a_rate_cost_of_a_constant_is_zero_and_its_weight_is_checked():
    """x'' = u from rest at x = 1, the rate of x the only cost: x stays at 1 (u = 0) at no cost, from a guess
    that moves; a weight of 0 or below is refused."""
    ph2 = Phase("rest", DOUBLE_INTEGRATOR, 5, 1.0)
    ph2.bound_at("start", "x", [0, 1], [1.0, 0.0], [1.0, 0.0])
    ph2.add_rate_cost(lambda x, u, z: x[0], 2.0)
    prob2 = MultiPhaseProblem()
    prob2.add_phase(ph2)
    prob2.set_objective(lambda ends: 0.0)
    sol2 = prob2.solve([Guess(1.0, np.array([0.0, 1.0]), np.array([[1.0, 0.0], [1.3, 0.2]]), np.zeros((2, 1)))],
                       IPOPT)
    assert sol2.success and sol2.objective == pytest.approx(0.0, abs=1e-9)
    np.testing.assert_allclose(sol2.phases[0].x[:, 0], 1.0, atol=1e-6)
    for w in (0.0, -1.0):
        with pytest.raises(ValueError, match="weight"):
            ph2.add_rate_cost(lambda x, u, z: x[0], w)
