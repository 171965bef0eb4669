"""jumpopt: optimal explosive motions of legged robots with elastic bi-articular actuation.

The wings, lowest first (each imports only from those before it; ``docs/architecture.md``):
``collocation`` (the generic multi-phase OCP layer), ``config``, ``robot``, ``sim``, ``jump``,
``baseline``, ``check``, ``plots``, ``app``; and ``workers`` (the task pool baseline and app share).
"""

from jumpopt.check.tracking import track_plan
from jumpopt.check.verify import Verification, verify
from jumpopt.collocation import Guess, MultiPhaseProblem, Phase
from jumpopt.config import Config, ConfigError, load_config
from jumpopt.jump import JumpProblem, JumpSolution, JumpTrajectory
from jumpopt.robot import Robot

__all__ = ["Config", "ConfigError", "Guess", "JumpProblem", "JumpSolution", "JumpTrajectory", "MultiPhaseProblem",
           "Phase", "Robot", "Verification", "load_config", "track_plan", "verify"]
__version__ = "0.1.0"
