"""A generic multi-phase direct-collocation layer over CasADi and IPOPT (it knows nothing about legs)."""

from .phase import Ends, Phase
from .problem import Guess, Layout, MultiPhaseProblem, Parameter, SolverAborted
from .solution import PhaseSolution, Solution
from .transcription import SCHEME_NAMES, graded_mesh

__all__ = ["Ends", "Guess", "Layout", "MultiPhaseProblem", "Parameter", "Phase", "PhaseSolution", "SCHEME_NAMES",
           "Solution",
           "SolverAborted", "graded_mesh"]
