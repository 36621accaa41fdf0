"""The QP data, independent of any library.

    minimise ½ xᵀ H x + gᵀ x   subject to   lower ≤ x ≤ upper,   row_lower ≤ C x ≤ row_upper

with x = q̈ (rad/s²). The row count is fixed at the sum of the constraints' ``max_rows``; unused
rows are zero with infinite bounds, so a persistent solver keeps its dimensions.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from taskqp.constraints.base import INFINITY


@dataclass
class QPProblem:
    H: np.ndarray  # (n, n)
    g: np.ndarray  # (n,)
    lower: np.ndarray  # (n,)
    upper: np.ndarray  # (n,)
    C: np.ndarray  # (m, n)
    row_lower: np.ndarray  # (m,)
    row_upper: np.ndarray  # (m,)

    @classmethod
    def allocate(cls, n: int, m: int) -> QPProblem:
        return cls(
            np.zeros((n, n)),
            np.zeros(n),
            np.full(n, -INFINITY),
            np.full(n, INFINITY),
            np.zeros((m, n)),
            np.full(m, -INFINITY),
            np.full(m, INFINITY),
        )

    @property
    def n(self) -> int:
        return self.H.shape[0]

    @property
    def m(self) -> int:
        return self.C.shape[0]

    def violation(self, x: np.ndarray) -> float:
        """Largest bound or row violation at x (same units as the rows)."""
        worst = max(float(np.max(self.lower - x, initial=0.0)), float(np.max(x - self.upper, initial=0.0)))
        if self.m:
            cx = self.C @ x
            worst = max(worst, float(np.max(self.row_lower - cx)), float(np.max(cx - self.row_upper)))
        return max(worst, 0.0)

    def copy(self) -> QPProblem:
        return QPProblem(
            *(
                a.copy()
                for a in (self.H, self.g, self.lower, self.upper, self.C, self.row_lower, self.row_upper)
            )
        )


@dataclass
class SolverResult:
    x: np.ndarray
    ok: bool
    status: str
    iterations: int = 0
    info: dict[str, float] = field(default_factory=dict)
