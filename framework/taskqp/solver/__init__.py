"""The QP over q̈: assembled from task and constraint rows, solved by a named backend."""

from taskqp.solver.backends import make_backend
from taskqp.solver.problem import QPProblem, SolverResult

__all__ = ["QPProblem", "SolverResult", "make_backend"]
