"""A periodic boundary over a phase sequence (MultiPhaseProblem.add_periodic), on a problem whose optimum is known
in closed form."""

import math

import casadi as ca
import numpy as np
import pytest

from jumpopt.collocation import Guess, MultiPhaseProblem, Phase

IPOPT = {"tol": 1e-10, "print_level": 0}
X1, U1 = ca.SX.sym("x"), ca.SX.sym("u")
A = 1.0
DECAY = ca.Function("decay", [X1, U1], [-A * X1 + U1])
EFFORT = ca.Function("effort", [X1, U1], [U1 ** 2])


def _cycle(T1, T2, periodic=True, sch="hermite-simpson", N=24):
    """x' = -a x + u over two phases of durations T1 (fixed) and T2 (fixed or (lb, ub)), x(0) = 1, cost int u^2;
    periodic: x at the end of the second phase equals x at the start of the first."""
    p0 = Phase("one", DECAY, N, T1, scheme=sch, running_cost=EFFORT)
    p1 = Phase("two", DECAY, N, T2, scheme=sch, running_cost=EFFORT)
    p0.bound_at("start", "x", [0], 1.0, 1.0)
    prob = MultiPhaseProblem()
    i, j = prob.add_phase(p0), prob.add_phase(p1)
    prob.link_states(i, j)
    if periodic:
        prob.add_periodic(i, j)
    prob.set_objective(lambda ends: 0.0)
    guess = [Guess(T1, np.array([0.0, 1.0]), np.array([[1.0], [0.8]])),
             Guess(T1 if np.isscalar(T2) else 0.5 * sum(T2), np.array([0.0, 1.0]), np.array([[0.8], [1.0]]))]
    return prob, guess


@pytest.mark.parametrize("sch", ["hermite-simpson", "radau-3"])
def test_the_least_effort_periodic_orbit_of_a_decaying_state(sch):
    """min int u^2 for x' = -a x + u, x(0) = x(T) = 1, T = T1 + T2: Pontryagin gives u = c e^{a t} with
    c = 2 a / (e^{a T} + 1), cost 2 a tanh(a T / 2) (1.5232 for a = 1, T = 2), x(t) = e^{-a t}
    (1 + c (e^{2 a t} - 1) / (2 a)); the orbit's two phases meet at t = T1. Without the periodic row the end is
    free and the least effort is zero (u = 0, x decays)."""
    T1, T2 = 0.8, 1.2
    T = T1 + T2
    prob, guess = _cycle(T1, T2, sch=sch)
    sol = prob.solve(guess, IPOPT)
    assert sol.success, sol.status
    assert sol.objective == pytest.approx(2 * A * math.tanh(A * T / 2), rel=1e-6)
    c = 2 * A / (math.exp(A * T) + 1)
    for ps in sol.phases:
        x_exact = np.exp(-A * ps.t) * (1 + c * (np.exp(2 * A * ps.t) - 1) / (2 * A))
        np.testing.assert_allclose(ps.x[:, 0], x_exact, atol=1e-5)      # radau-3, linear controls: 1.2e-6
    assert sol.phases[1].x[-1, 0] == pytest.approx(sol.phases[0].x[0, 0], abs=1e-9)
    free, guess = _cycle(T1, T2, periodic=False, sch=sch)
    sol_free = free.solve(guess, IPOPT)
    assert sol_free.success and sol_free.objective == pytest.approx(0.0, abs=1e-9)
    assert sol_free.phases[1].x[-1, 0] == pytest.approx(math.exp(-A * T), rel=1e-5)


def test_a_free_period_takes_the_shortest_cycle_and_an_offset_shifts_the_end():
    """The cost 2 a tanh(a T / 2) grows with T: with the second phase free in [0.3, 2] the optimum takes the
    shortest, T = 0.8 + 0.3. With offset d the end is x(0) + d: x(T) = 1 + d, the cost of the boundary value
    problem from 1 to 1 + d: (e^{aT}(1 + d) - 1)^2 2 a / (e^{2 a T} - 1) ... checked against its closed form."""
    prob, guess = _cycle(0.8, (0.3, 2.0))
    sol = prob.solve(guess, IPOPT)
    assert sol.success and sol.phases[1].T == pytest.approx(0.3, abs=1e-6)
    assert sol.objective == pytest.approx(2 * A * math.tanh(A * 1.1 / 2), rel=1e-6)
    d, T = 0.5, 2.0
    p0 = Phase("one", DECAY, 24, 1.0, running_cost=EFFORT)
    p1 = Phase("two", DECAY, 24, 1.0, running_cost=EFFORT)
    p0.bound_at("start", "x", [0], 1.0, 1.0)
    shifted = MultiPhaseProblem()
    shifted.add_phase(p0), shifted.add_phase(p1)
    shifted.link_states(0, 1)
    shifted.add_periodic(0, 1, offset=[d])
    shifted.set_objective(lambda ends: 0.0)
    s2 = shifted.solve([Guess(1.0, np.array([0.0, 1.0]), np.array([[1.0], [1.2]])),
                        Guess(1.0, np.array([0.0, 1.0]), np.array([[1.2], [1.5]]))], IPOPT)
    # x(T) = e^{-aT} (1 + c (e^{2aT} - 1) / (2a)) = 1 + d  ->  c; cost c^2 (e^{2aT} - 1) / (2a)
    e = math.exp(A * T)
    c = ((1 + d) * e - 1) * 2 * A / (e * e - 1)
    assert s2.success and s2.phases[1].x[-1, 0] == pytest.approx(1 + d, abs=1e-9)
    assert s2.objective == pytest.approx(c * c * (e * e - 1) / (2 * A), rel=1e-6)


def test_periodic_is_checked_and_refused_by_the_stagewise_transcription():
    prob, _ = _cycle(0.8, 1.2)
    with pytest.raises(ValueError, match="phases 0 and 4"):
        prob.add_periodic(0, 4)
    p = MultiPhaseProblem(solver="fatrop")
    p.add_phase(Phase("one", DECAY, 4, 1.0, running_cost=EFFORT))
    p.add_phase(Phase("two", DECAY, 4, 1.0, running_cost=EFFORT))
    p.link_states(0, 1)
    p.add_periodic(0, 1)
    p.set_objective(lambda ends: 0.0)
    with pytest.raises(ValueError, match="stage-wise .*several phases"):
        p.stage_nlp()
