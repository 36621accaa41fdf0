"""The generalized momentum observer (De Luca & Mattone, ICRA 2005; Haddadin et al., T-RO 2017).

Rigid model of the monitored arm (the other joints held at their default posture), with the rotor
inertia the simulator reflects through the gears added to M's diagonal and its friction model:

    (M + A) q̈ + C q̇ + g + τ_f = τ_m + τ_ext,    p = (M + A) q̇,    β = g − Cᵀ q̇

Discrete residual at step T (../shared/reference/pepper-actuation-and-baselines.md §4b):
S_k = S_{k−1} + T (τ_m,k − τ̂_f,k − β_k + r_{k−1}),  r_k = K_O (p_k − p_0 − S_k); with an exact model r is
τ_ext through a first-order low-pass of time constant 1/K_O. It needs the actuator torque τ_m, which
the real Pepper does not report (currents are exposed, unscaled): in simulation it is an oracle, and
the baseline is also run with a noisy, mis-scaled torque. Detection: |r_j| ≥ θ_j, θ_j calibrated on
free motion.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pinocchio as pin

from taskqp.robot.model import RobotModel

GAIN = 25.0  # 1/s, K_O: a 40 ms time constant, within the 10–100 ms usual (§4b)


class MomentumObserver:
    """Residual r (N·m) of the arm joints ``joints`` over consecutive samples."""

    def __init__(
        self,
        robot: RobotModel,
        joints: Sequence[str],
        dt: float,
        *,
        armature: Sequence[float],
        coulomb: Sequence[float],
        viscous: Sequence[float],
        gain: float = GAIN,
    ) -> None:
        self.robot = robot
        self.idx = np.array([robot.joint_index(j) for j in joints], int)
        self.dt = dt
        self.armature = np.diag(np.asarray(armature, float))  # kg·m²
        self.coulomb = np.asarray(coulomb, float)  # N·m
        self.viscous = np.asarray(viscous, float)  # N·m·s/rad
        self.gain = gain
        self._data = robot.model.createData()

    def _terms(self, q_arm: np.ndarray, v_arm: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(M + A) and β = g − Cᵀq̇ of the arm at (q, q̇), other joints still at their default."""
        m, d, i = self.robot.model, self._data, self.idx
        q = self.robot.default_q.copy()
        v = np.zeros(self.robot.nv)
        q[i], v[i] = q_arm, v_arm
        M = pin.crba(m, d, q)
        M = np.triu(M) + np.triu(M, 1).T
        C = pin.computeCoriolisMatrix(m, d, q, v)
        g = pin.computeGeneralizedGravity(m, d, q)
        beta = g[i] - C[np.ix_(i, i)].T @ v_arm
        return M[np.ix_(i, i)] + self.armature, beta

    def run(self, q: np.ndarray, qdot: np.ndarray, tau: np.ndarray, episode: np.ndarray) -> np.ndarray:
        """r (rows × joints, N·m) for consecutive rows of (q rad, q̇ rad/s, τ_m N·m); restarts at each
        episode, where r = 0."""
        rows, n = q.shape
        out = np.zeros((rows, n))
        S = np.zeros(n)
        p0 = np.zeros(n)
        r = np.zeros(n)
        for k in range(rows):
            M, beta = self._terms(q[k], qdot[k])
            p = M @ qdot[k]
            if k == 0 or episode[k] != episode[k - 1]:
                S[:], p0[:], r[:] = 0.0, p, 0.0
                continue
            friction = self.coulomb * np.sign(qdot[k]) + self.viscous * qdot[k]
            S += self.dt * (tau[k] - friction - beta + r)
            r = self.gain * (p - p0 - S)
            out[k] = r
        return out


def corrupt_torque(
    tau: np.ndarray, rng: np.random.Generator, scale: float = 0.8, noise: float = 0.1
) -> np.ndarray:
    """A torque as a current sensor with a wrong torque constant would give: ``scale`` · τ plus white
    noise of ``noise`` N·m (std)."""
    return scale * tau + rng.normal(0.0, noise, tau.shape)
