"""The compiled log maps (taskqp.tasks.lie) against pinocchio's, and the frame tasks' e, J and J̇q̇
against the same quantities built from pinocchio's Python calls (the slow path they replaced)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from taskqp.robot.state import LOCAL, RobotState
from taskqp.tasks import lie
from tests.conftest import robot

# From 0 through the series' switch, pinocchio's own switch (~1.2e-4 rad) and up to π.
ANGLES = [
    0.0,
    1e-9,
    1e-6,
    1e-4,
    3e-4,
    1e-3,
    0.01,
    0.0999,
    0.1001,
    0.5,
    1.0,
    2.0,
    2.9,
    3.1,
    np.pi - 1e-7,
    np.pi,
]
# Where pinocchio's Jlog keeps every digit: its series (θ < 1.2e-4) and, above 0.1 rad, its closed
# form. In between it evaluates 1/θ² − cot(θ/2)/(2θ) and −2/θ⁴ + … as written and loses up to ~1e-6
# to cancellation; there the Jacobians are held to finite differences of the log instead.
PINOCCHIO_EXACT = [a for a in ANGLES if a < 1.2e-4 or a > 0.1]


def _poses(angle: float, count: int = 10, seed: int = 0) -> list[pin.SE3]:
    rng = np.random.default_rng(seed)
    poses = []
    for _ in range(count):
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        poses.append(pin.SE3(pin.exp3(angle * axis), rng.normal(size=3)))
    return poses


def _log6(M: pin.SE3) -> tuple[np.ndarray, float]:
    out = np.zeros(6)
    theta = lie.log6(np.array(M.rotation), np.array(M.translation), out)
    return out, theta


def _jlog6(M: pin.SE3) -> np.ndarray:
    e, theta = _log6(M)
    out = np.zeros((6, 6))
    lie.jlog6(theta, e[3:], np.array(M.translation), out)
    return out


@pytest.mark.parametrize("angle", ANGLES)
def test_log_and_exp_match_pinocchio(angle: float) -> None:
    for M in _poses(angle):
        e, theta = _log6(M)
        expected = pin.log6(M).vector
        if angle == np.pi:  # the axis' sign is arbitrary at π: either twist is the log
            assert np.allclose(pin.exp6(pin.Motion(e)).homogeneous, M.homogeneous, atol=1e-12)
            continue
        np.testing.assert_allclose(e, expected, rtol=0, atol=1e-12)
        assert theta == pytest.approx(np.linalg.norm(pin.log3(M.rotation)), abs=1e-12)
        w = np.zeros(3)
        assert lie.log3(np.array(M.rotation), w) == pytest.approx(theta, abs=1e-12)
        np.testing.assert_allclose(w, pin.log3(M.rotation), rtol=0, atol=1e-12)
        R, p = np.zeros((3, 3)), np.zeros(3)
        lie.exp6(expected, R, p)
        np.testing.assert_allclose(R, pin.exp6(pin.Motion(expected)).rotation, rtol=0, atol=1e-13)
        np.testing.assert_allclose(p, pin.exp6(pin.Motion(expected)).translation, rtol=0, atol=1e-12)


@pytest.mark.parametrize("angle", PINOCCHIO_EXACT)
def test_jlog_matches_pinocchio(angle: float) -> None:
    for M in _poses(angle, seed=1):
        np.testing.assert_allclose(_jlog6(M), pin.Jlog6(M), rtol=0, atol=1e-12)
        e, theta = _log6(M)
        if angle == np.pi:
            continue
        J3 = np.zeros((3, 3))
        lie.jlog3(theta, e[3:], J3)
        np.testing.assert_allclose(J3, pin.Jlog3(M.rotation), rtol=0, atol=1e-12)


@pytest.mark.parametrize("angle", [a for a in ANGLES if a < np.pi - 1e-3])
def test_jlog6_is_the_derivative_of_log6(angle: float) -> None:
    """d log(M exp(δ))/dδ by central differences (error ~1e-10 at h = 1e-5)."""
    h = 1e-5
    for M in _poses(angle, seed=2):
        fd = np.zeros((6, 6))
        for j in range(6):
            step = np.zeros(6)
            step[j] = h
            plus, _ = _log6(M * pin.exp6(pin.Motion(step)))
            minus, _ = _log6(M * pin.exp6(pin.Motion(-step)))
            fd[:, j] = (plus - minus) / (2 * h)
        np.testing.assert_allclose(_jlog6(M), fd, rtol=0, atol=1e-8)


def _pinocchio_frame_log(task: str, target: pin.SE3, state: RobotState, fid: int) -> tuple[np.ndarray, ...]:
    """e, J, J̇q̇ as the tasks computed them with pinocchio's calls before lie.frame_log."""
    placement = state.frame_placement(fid)
    body, drift = state.frame_jacobian(fid, LOCAL), state.frame_drift(fid, LOCAL)
    if task == "transform":
        pose = target.actInv(placement)
        error, jlog = pin.log6(pose).vector, pin.Jlog6(pose)

        def log_along(s: float) -> np.ndarray:
            return pin.log6(pose * pin.exp6(s * twist)).vector
    else:
        rotation = target.rotation.T @ placement.rotation
        error, jlog = pin.log3(rotation), pin.Jlog3(rotation)
        body, drift = body[3:], drift[3:]

        def log_along(s: float) -> np.ndarray:
            return pin.log3(rotation @ pin.exp3(s * twist))

    twist = body @ state.v
    h = lie.CURVATURE_STEP / np.linalg.norm(twist)
    curvature = (log_along(h) - 2 * error + log_along(-h)) / h**2
    return error, jlog @ body, jlog @ drift + curvature


@pytest.mark.parametrize("task", ["transform", "orientation"])
@pytest.mark.parametrize("angle", [0.3, 1.5, 2.8])  # pinocchio's Jlog is exact here (see above)
def test_frame_log_matches_the_pinocchio_calls(task: str, angle: float) -> None:
    model = robot("panda")
    state = RobotState(model)
    fid = model.frame_id("panda_hand")
    rng = np.random.default_rng(3)
    for _ in range(5):
        q = rng.uniform(model.limits.lower, model.limits.upper)
        v = rng.uniform(-1.5, 1.5, model.nv)  # rad/s
        state.update(q, v)
        axis = rng.normal(size=3)
        target = state.frame_placement(fid) * pin.SE3(
            pin.exp3(angle * axis / np.linalg.norm(axis)), rng.normal(size=3)
        )
        dim = 6 if task == "transform" else 3
        error, jacobian, jdot = np.zeros(dim), np.zeros((dim, model.nv)), np.zeros(dim)
        rows = slice(0, 6) if task == "transform" else slice(3, 6)
        lie.frame_log(
            target.homogeneous,
            state.frame_placement(fid).homogeneous,
            state.frame_jacobian(fid, LOCAL)[rows],
            state.frame_drift(fid, LOCAL)[rows],
            state.v,
            error,
            jacobian,
            jdot,
        )
        e_ref, J_ref, jdot_ref = _pinocchio_frame_log(task, target, state, fid)
        np.testing.assert_allclose(error, e_ref, rtol=0, atol=1e-12)
        np.testing.assert_allclose(jacobian, J_ref, rtol=0, atol=1e-11)
        # The second difference divides the logs' last-digit differences by h² (~1e-6 s²).
        np.testing.assert_allclose(jdot, jdot_ref, rtol=0, atol=1e-7 * max(1.0, np.abs(jdot_ref).max()))
