"""The jump as an optimal control problem: the two-phase OCP built on the collocation layer, its
constraints, objective, guesses, the physical bound and the solved trajectory. Imports: collocation,
robot, sim (for replays), config.
"""

from jumpopt.jump.problem import JumpProblem, JumpSolution
from jumpopt.jump.trajectory import JumpTrajectory

__all__ = ["JumpProblem", "JumpSolution", "JumpTrajectory"]
