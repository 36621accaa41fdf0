"""The methods an evaluation compares: residuals per sample and joint, with a threshold each.

* every trained family (``raw``, ``bias``, ``linear``, ``tree``, ``xgboost``, ``linear+xgboost``,
  ``xgboost+history``):
  r = ε − ε_exp (rad), contact |r| ≥ δ (≥ max(δ, κ · spread) for a family with a spread model, and
  ``<kind> fixed δ`` the same family at δ alone); a push that raises q makes r negative;
* the generalized momentum observer (:mod:`.momentum`) fed the simulator's true actuator torque
  (``momentum_oracle``) or a noisy, mis-scaled one (``momentum_noisy``): r ≈ τ_ext (N·m) low-passed,
  contact |r| ≥ θ_j, θ_j the largest |r_j| on the training free motion (the textbook choice) times a
  scale that the δ sweep maps to (δ / δ_paper).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from taskqp_plugins.observer.momentum import MomentumObserver, corrupt_torque


@dataclass
class Scores:
    """One method's residuals on one dataset."""

    name: str
    residual: np.ndarray  # rows × joints, in ``unit``
    unit: str  # "rad" or "N·m"
    direction_sign: float  # sign(r) = direction_sign · sign(τ_ext) when right
    base_threshold: np.ndarray | None = None  # N·m per joint for momentum methods; None: δ itself
    floor: np.ndarray | None = None  # rad, rows × joints: κ · spread, the threshold where above δ

    def threshold(self, delta: float, delta_ref: float) -> np.ndarray:
        """Threshold per joint (or rows × joints) for an evaluation at δ (rad); momentum methods scale θ
        by δ/δ_ref."""
        if self.base_threshold is not None:
            return self.base_threshold * (delta / delta_ref)
        if self.floor is not None:
            return np.maximum(delta, self.floor)
        return np.full(self.residual.shape[1], delta)

    def flags(self, delta: float, delta_ref: float) -> np.ndarray:
        return np.abs(self.residual) >= self.threshold(delta, delta_ref)


MOMENTUM_METHODS = ("momentum_oracle", "momentum_noisy")


def momentum_inputs(table: Any, joints: list[str]) -> dict[str, np.ndarray]:
    """The momentum observer's inputs from a dataset: truth at each reading's cycle (optimistic: a
    robot would differentiate its encoders) and the true actuator torque."""

    def stack(kind: str) -> np.ndarray:
        return np.column_stack([np.asarray(table[f"{kind}.{j}"], dtype=float) for j in joints])

    return {
        "q": stack("q_true"),
        "qdot": stack("qdot_true"),
        "tau": stack("tau_act"),
        "episode": np.asarray(table["episode"]),
    }


def momentum_residuals(
    observer: MomentumObserver, inputs: dict[str, np.ndarray], seed: int = 0
) -> dict[str, np.ndarray]:
    """Residuals of both momentum variants on one dataset (N·m, rows × joints)."""
    rng = np.random.default_rng(seed)
    q, qdot, tau, episode = inputs["q"], inputs["qdot"], inputs["tau"], inputs["episode"]
    return {
        "momentum_oracle": observer.run(q, qdot, tau, episode),
        "momentum_noisy": observer.run(q, qdot, corrupt_torque(tau, rng), episode),
    }
