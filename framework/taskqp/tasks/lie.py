"""The log maps of SO(3) and SE(3), their Jacobians and the tasks' curvature term, compiled.

The orientation and transform tasks need, every step, e = log(M), Jlog(M) and (d/dt Jlog) ν: with
pinocchio's Python bindings that is ~8 calls of ~1 µs each (log, Jlog, and the curvature's central
second difference, two of exp, product and log). Here it is one compiled call on the arrays.

The formulas are the textbook closed forms (Barfoot, *State Estimation for Robotics*, §7.1; Solà et
al., *A micro Lie theory for state estimation in robotics*, arXiv:1812.01537, App. A–D), written so
that none loses digits: angles from atan2, 1 − cos θ as 2 sin²(θ/2), and series below
``SERIES_ANGLE`` where a closed form would subtract nearly equal terms. They agree with pinocchio's
``log3``/``Jlog3``/``log6``/``Jlog6`` (tests/tasks/test_lie.py holds them to it), which keep fewer
digits between ~1e-4 and ~0.1 rad (1/θ² − cot(θ/2)/(2θ) evaluated as written).

Twists and errors are linear part first (m, m/s), then angular (rad, rad/s), pinocchio's order.
"""

from __future__ import annotations

import math

import numba
import numpy as np

SERIES_ANGLE = 0.1  # rad: below it the coefficients come from their Taylor series (error < 1e-16)
CURVATURE_STEP = 1e-3  # ‖h ν‖ (rad or m) of the curvature's second difference: error ~1e-8 up to 3 rad
NEAR_PI = -0.99  # cos θ below it: the axis from R's symmetric part (sin θ too small to divide by)


@numba.njit("UniTuple(f8, 3)(f8)", cache=True)
def _coefficients(theta: float) -> tuple[float, float, float]:
    """(α, β, β'/θ) at the angle θ (rad): α = (θ/2) cot(θ/2), β = (1 − α)/θ² and β' = dβ/dθ.

    V⁻¹(ω) = α I − ½[ω]× + β ωωᵀ and Jlog₃(ω) = α I + ½[ω]× + β ωωᵀ."""
    t2 = theta * theta
    if theta < SERIES_ANGLE:  # β = 1/12 + θ²/720 + θ⁴/30240 + θ⁶/1209600 + …
        beta = 1.0 / 12.0 + t2 * (1.0 / 720.0 + t2 * (1.0 / 30240.0 + t2 / 1209600.0))
        beta_dot = 1.0 / 360.0 + t2 * (1.0 / 7560.0 + t2 * (1.0 / 201600.0 + t2 / 5987520.0))
        return 1.0 - t2 * beta, beta, beta_dot
    half = 0.5 * theta
    s = math.sin(half)
    alpha = half * math.cos(half) / s
    beta = (1.0 - alpha) / t2
    # β' = −2/θ³ + (1 + sin θ/θ) / (2θ (1 − cos θ)), with 1 − cos θ = 2 sin²(θ/2)
    beta_dot = -2.0 / (t2 * t2) + (1.0 + math.sin(theta) / theta) / (4.0 * t2 * s * s)
    return alpha, beta, beta_dot


@numba.njit("void(f8[:, :], f8[:])", cache=True)
def _add_half_hat(M: np.ndarray, v: np.ndarray) -> None:
    """M += ½ [v]×, [v]× the cross-product matrix of v (3)."""
    M[0, 1] -= 0.5 * v[2]
    M[1, 0] += 0.5 * v[2]
    M[0, 2] += 0.5 * v[1]
    M[2, 0] -= 0.5 * v[1]
    M[1, 2] -= 0.5 * v[0]
    M[2, 1] += 0.5 * v[0]


@numba.njit("f8(f8[:, :], f8[:])", cache=True)
def log3(R: np.ndarray, out: np.ndarray) -> float:
    """ω = log(R) into ``out`` (rad, θ ∈ [0, π]); returns θ = ‖ω‖."""
    sx = 0.5 * (R[2, 1] - R[1, 2])  # sin θ · axis
    sy = 0.5 * (R[0, 2] - R[2, 0])
    sz = 0.5 * (R[1, 0] - R[0, 1])
    c = 0.5 * (R[0, 0] + R[1, 1] + R[2, 2] - 1.0)  # cos θ
    s = math.sqrt(sx * sx + sy * sy + sz * sz)
    theta = math.atan2(s, c)
    if c > NEAR_PI:
        k = theta / s if s > 0.0 else 1.0  # θ / sin θ
        out[0], out[1], out[2] = k * sx, k * sy, k * sz
        return theta
    # (R + Rᵀ)/2 − cos θ I = (1 − cos θ) u uᵀ: the axis from its largest column, signed as sin θ u.
    i = 0
    if R[1, 1] > R[i, i]:
        i = 1
    if R[2, 2] > R[i, i]:
        i = 2
    norm = math.sqrt((R[i, i] - c) * (1.0 - c))
    for j in range(3):
        out[j] = (0.5 * (R[i, j] + R[j, i]) - (c if i == j else 0.0)) / norm
    if out[0] * sx + out[1] * sy + out[2] * sz < 0.0:
        theta = -theta
    for j in range(3):
        out[j] *= theta
    return abs(theta)


@numba.njit("void(f8, f8[:], f8[:, :])", cache=True)
def jlog3(theta: float, w: np.ndarray, out: np.ndarray) -> None:
    """Jlog₃ at ω = ``w`` (‖ω‖ = θ) into ``out`` (3×3): d log(R exp(δ))/dδ at δ = 0."""
    alpha, beta, _ = _coefficients(theta)
    for i in range(3):
        for j in range(3):
            out[i, j] = beta * w[i] * w[j]
        out[i, i] += alpha
    _add_half_hat(out, w)


@numba.njit("f8(f8[:, :], f8[:], f8[:])", cache=True)
def log6(R: np.ndarray, p: np.ndarray, out: np.ndarray) -> float:
    """The twist (V⁻¹(ω) p, ω) = log(R, p) into ``out`` (6); returns θ = ‖ω‖."""
    w = out[3:]
    theta = log3(R, w)
    alpha, beta, _ = _coefficients(theta)
    wp = beta * (w[0] * p[0] + w[1] * p[1] + w[2] * p[2])
    out[0] = alpha * p[0] - 0.5 * (w[1] * p[2] - w[2] * p[1]) + wp * w[0]
    out[1] = alpha * p[1] - 0.5 * (w[2] * p[0] - w[0] * p[2]) + wp * w[1]
    out[2] = alpha * p[2] - 0.5 * (w[0] * p[1] - w[1] * p[0]) + wp * w[2]
    return theta


@numba.njit("void(f8, f8[:], f8[:], f8[:, :])", cache=True)
def jlog6(theta: float, w: np.ndarray, p: np.ndarray, out: np.ndarray) -> None:
    """Jlog₆ at (R, p), ω = log(R) = ``w`` (‖ω‖ = θ), into ``out`` (6×6): [[Jlog₃, C Jlog₃], [0, Jlog₃]]
    with C = ∂(V⁻¹(ω) p)/∂ω (the perturbation δ = (δv, δω) moves p by R δv and ω by Jlog₃ δω, and
    V⁻¹(ω) R = Jlog₃)."""
    A = np.empty((3, 3))
    jlog3(theta, w, A)
    _, beta, beta_dot = _coefficients(theta)
    wp = w[0] * p[0] + w[1] * p[1] + w[2] * p[2]
    # V⁻¹p = α p − ½ ω×p + β (ωᵀp) ω, α = 1 − βθ², so ∂α/∂ω = −(θ² β'/θ + 2β) ωᵀ:
    # C = (β'/θ (ωᵀp) ω − (θ² β'/θ + 2β) p) ωᵀ + β ω pᵀ + β (ωᵀp) I + ½ [p]×
    a = beta_dot * wp
    b = theta * theta * beta_dot + 2.0 * beta
    C = np.empty((3, 3))
    for i in range(3):
        u = a * w[i] - b * p[i]
        for j in range(3):
            C[i, j] = u * w[j] + beta * w[i] * p[j]
        C[i, i] += beta * wp
    _add_half_hat(C, p)
    for i in range(3):
        for j in range(3):
            out[i, j] = A[i, j]
            out[i + 3, j + 3] = A[i, j]
            out[i + 3, j] = 0.0
            s = 0.0
            for k in range(3):
                s += C[i, k] * A[k, j]
            out[i, j + 3] = s


@numba.njit("void(f8[:], f8[:, :], f8[:])", cache=True)
def exp6(twist: np.ndarray, R: np.ndarray, p: np.ndarray) -> None:
    """(R, p) = exp(ν) for the twist ν = (v, ω): R = I + a[ω]× + b[ω]×², p = (I + b[ω]× + c[ω]×²) v
    with a = sin θ/θ, b = (1 − cos θ)/θ², c = (θ − sin θ)/θ³."""
    vx, vy, vz, wx, wy, wz = twist[0], twist[1], twist[2], twist[3], twist[4], twist[5]
    t2 = wx * wx + wy * wy + wz * wz
    theta = math.sqrt(t2)
    if theta < SERIES_ANGLE:
        a = 1.0 - t2 / 6.0 * (1.0 - t2 / 20.0 * (1.0 - t2 / 42.0 * (1.0 - t2 / 72.0)))
        b = 0.5 * (1.0 - t2 / 12.0 * (1.0 - t2 / 30.0 * (1.0 - t2 / 56.0 * (1.0 - t2 / 90.0))))
        c = (1.0 - t2 / 20.0 * (1.0 - t2 / 42.0 * (1.0 - t2 / 72.0 * (1.0 - t2 / 110.0)))) / 6.0
    else:
        s = math.sin(0.5 * theta) / (0.5 * theta)
        a = math.sin(theta) / theta
        b = 0.5 * s * s
        c = (1.0 - a) / t2
    # [ω]×² = ωωᵀ − θ² I
    W = np.array(((0.0, -wz, wy), (wz, 0.0, -wx), (-wy, wx, 0.0)))
    w = (wx, wy, wz)
    v = (vx, vy, vz)
    for i in range(3):
        pi = 0.0
        for j in range(3):
            sq = w[i] * w[j] - (t2 if i == j else 0.0)
            R[i, j] = a * W[i, j] + b * sq + (1.0 if i == j else 0.0)
            pi += (b * W[i, j] + c * sq + (1.0 if i == j else 0.0)) * v[j]
        p[i] = pi


@numba.njit("f8(f8[:, :], f8[:], f8[:])", cache=True)
def _log(R: np.ndarray, p: np.ndarray, out: np.ndarray) -> float:
    """log₆(R, p) into ``out`` if it has 6 entries, else log₃(R); returns θ."""
    return log6(R, p, out) if out.shape[0] == 6 else log3(R, out)


@numba.njit("void(f8[:, :], f8[:, :], f8[:, :], f8[:], f8[:], f8[:], f8[:, :], f8[:])", cache=True)
def frame_log(
    target: np.ndarray,
    placement: np.ndarray,
    body_jacobian: np.ndarray,
    body_drift: np.ndarray,
    v: np.ndarray,
    error: np.ndarray,
    jacobian: np.ndarray,
    jdot_qdot: np.ndarray,
) -> None:
    """A frame's log error against its target, e = log(T⁻¹ M) (6-D: log₆; 3-D: log₃ of the rotation),
    its Jacobian J = Jlog J_b and J̇q̇ = Jlog J̇_b q̇ + (d/dt Jlog) ν, into ``error``, ``jacobian`` and
    ``jdot_qdot``.

    ``target`` and ``placement`` are T and M as 4×4 homogeneous matrices (world); ``body_jacobian``
    and ``body_drift`` the frame's LOCAL Jacobian and drift, all six rows for log₆, the angular three
    for log₃; ``v`` is q̇. (d/dt Jlog) ν = d²/ds² log(T⁻¹ M exp(s ν)) at s = 0, ν = J_b q̇ the body
    twist, as a central second difference of the exact log (no closed form of log's second
    derivative is at hand) at ‖h ν‖ = CURVATURE_STEP."""
    dim = error.shape[0]
    R = np.empty((3, 3))  # T⁻¹ M = (Rₜᵀ R, Rₜᵀ (p − pₜ))
    p = np.zeros(3)
    for i in range(3):
        for j in range(3):
            s = 0.0
            for k in range(3):
                s += target[k, i] * placement[k, j]
            R[i, j] = s
            p[i] += target[j, i] * (placement[j, 3] - target[j, 3])
    theta = _log(R, p, error)
    jlog = np.empty((dim, dim))
    if dim == 6:
        jlog6(theta, error[3:], p, jlog)
    else:
        jlog3(theta, error, jlog)
    nv = v.shape[0]
    twist = np.zeros(6)  # the body twist ν, as a 6-vector (linear part zero for log₃)
    first = 6 - dim
    for i in range(dim):
        s = 0.0
        for j in range(nv):
            s += body_jacobian[i, j] * v[j]
        twist[first + i] = s
    for i in range(dim):
        for j in range(nv):
            s = 0.0
            for k in range(dim):
                s += jlog[i, k] * body_jacobian[k, j]
            jacobian[i, j] = s
        s = 0.0
        for k in range(dim):
            s += jlog[i, k] * body_drift[k]
        jdot_qdot[i] = s
    speed = math.sqrt(twist.dot(twist))
    if speed == 0.0:
        return
    h = CURVATURE_STEP / speed  # s
    step = np.empty(6)
    E_R, E_p = np.empty((3, 3)), np.empty(3)
    R_s, p_s = np.empty((3, 3)), np.empty(3)
    along = np.empty((2, dim))  # log(T⁻¹ M exp(±h ν))
    for n, sign in enumerate((1.0, -1.0)):
        for i in range(6):
            step[i] = sign * h * twist[i]
        exp6(step, E_R, E_p)
        for i in range(3):
            for j in range(3):
                R_s[i, j] = R[i, 0] * E_R[0, j] + R[i, 1] * E_R[1, j] + R[i, 2] * E_R[2, j]
            p_s[i] = R[i, 0] * E_p[0] + R[i, 1] * E_p[1] + R[i, 2] * E_p[2] + p[i]
        _log(R_s, p_s, along[n])
    for i in range(dim):
        jdot_qdot[i] += (along[0, i] - 2.0 * error[i] + along[1, i]) / (h * h)
