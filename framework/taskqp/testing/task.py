"""``check_task``: e, J, J̇q̇ and the rows of a task against finite differences, at e = 0 and e ≠ 0."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from taskqp.robot.model import RobotModel
from taskqp.robot.state import RobotState
from taskqp.tasks.base import Task
from taskqp.testing._common import build, fail, random_state, robot_model


class _Probe:
    """Evaluates one task at chosen states and compares what it reports with finite differences."""

    def __init__(self, task: Task, state: RobotState, name: str, step: float, tolerance: float) -> None:
        self.task, self.state, self.name = task, state, name
        self.step, self.tolerance = step, tolerance
        self.joints = task.robot.joint_names

    def _at(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(e, J q̇) from ``compute`` alone (J not masked) at (q, v)."""
        self.state.update(q, v)
        self.task.compute(self.state)
        return self.task.error.copy(), self.task.jacobian @ v

    def _derivative(self, q: np.ndarray, v: np.ndarray, direction: np.ndarray, which: int) -> np.ndarray:
        h = self.step
        return (self._at(q + h * direction, v)[which] - self._at(q - h * direction, v)[which]) / (2 * h)

    def _compare(self, expected: np.ndarray, got: np.ndarray, check: str, where: str, source: str) -> None:
        scale = max(1.0, float(np.max(np.abs(expected), initial=0.0)))
        gap = np.abs(got - expected) / scale
        i = int(np.argmax(gap)) if gap.size else 0
        if gap.size and gap[i] > self.tolerance:
            raise fail(
                self.name,
                check,
                f"row {i} is {got[i]:.6g} against {expected[i]:.6g} from {source} "
                f"(relative error {gap[i]:.3g} > {self.tolerance:.3g})",
                where,
            )

    def check(self, q: np.ndarray, v: np.ndarray, where: str) -> float:
        """J column by column, J̇q̇, and the rows at (q, v); returns ‖e‖ there."""
        task, state = self.task, self.state
        state.update(q, v)
        task.update(state)
        error, jacobian, drift = task.error.copy(), task.jacobian.copy(), task.jdot_qdot.copy()
        A, b = task.A.copy(), task.b.copy()
        norm = float(np.linalg.norm(error))
        where = f"{where}, ‖e‖ = {norm:.3g}"
        unit = np.zeros(len(q))
        for j, joint in enumerate(self.joints):
            column = f"Jacobian column {j} ({joint})"
            if task.selection is not None and not task.selection[j]:
                if np.any(jacobian[:, j]):
                    raise fail(self.name, column, "not zero, but the joint is not in `joints`", where)
                continue
            unit[:] = 0.0
            unit[j] = 1.0
            fd = self._derivative(q, v, unit, 0)
            self._compare(fd, jacobian[:, j], column, where, "finite differences of e")
        fd = self._derivative(q, v, v, 1)
        self._compare(fd, drift, "J̇q̇", where, "finite differences of J q̇ along q̇")
        # Rows: A = √w W J, b = √w W (−K e − D ė + a_ref − J̇q̇), ė the true rate of e along q̇.
        edot = self._derivative(q, v, v, 0) - task.ref_velocity
        scale = math.sqrt(task.weight) * task.dim_weight
        for i in range(task.dim):
            self._compare(scale[i] * jacobian[i], A[i], f"A row {i} ≠ √w W J", where, "√w W J")
        expected = scale * (-task.stiffness * error - task.damping * edot + task.ref_acceleration - drift)
        self._compare(expected, b, "b ≠ √w W (a* − J̇q̇)", where, "the formula with ė by finite differences")
        return norm


def check_task(
    type_name: str | type[Task],
    params: dict[str, Any],
    robot: str | RobotModel,
    *,
    samples: int = 5,
    seed: int = 0,
    step: float = 1e-6,
    tolerance: float = 1e-5,
) -> float:
    """Shapes and finiteness; J (column by column, over the task's ``joints`` only), J̇q̇ and the rows
    against finite differences at three states per sample: the configured target, the held target
    (e = 0), and a second random state away from it (e ≠ 0, large rotations included). Returns the
    largest ‖e‖ checked."""
    model = robot_model(robot)
    cls, cfg = build("tasks", type_name, params)
    name = cfg.type
    assert issubclass(cls, Task), f"{cls.__name__} does not derive from taskqp.tasks.base.Task"
    rng = np.random.default_rng(seed)
    state = RobotState(model)
    nv = model.nv
    largest = 0.0
    for k in range(samples):
        task = cls(cfg, model)
        probe = _Probe(task, state, name, step, tolerance)
        q, v = random_state(model, rng)
        state.update(q, v)
        task.reset(state)
        task.update(state)
        where = f"sample {k} of seed {seed}"
        dim = task.dim
        for what, shape in (
            ("error", (dim,)),
            ("jacobian", (dim, nv)),
            ("jdot_qdot", (dim,)),
            ("A", (dim, nv)),
            ("b", (dim,)),
        ):
            value = getattr(task, what)
            if value.shape != shape:
                raise fail(name, "shapes", f"{what} has shape {value.shape}, expected {shape}", where)
            if not np.all(np.isfinite(value)):
                raise fail(name, "finite", f"{what} is not finite", where)
        if cfg.damping is None and not math.isclose(task.damping, 2 * math.sqrt(task.stiffness)):
            raise fail(
                name, "default damping", f"{task.damping} ≠ 2√K = {2 * math.sqrt(task.stiffness)}", where
            )
        largest = max(largest, probe.check(q, v, f"{where}, at the configured target"))
        state.update(q, v)
        task.hold(state)
        task.update(state)
        if not np.allclose(task.error, 0.0, atol=1e-9):
            raise fail(name, "hold()", f"left ‖e‖ = {np.linalg.norm(task.error):.3g}, expected 0", where)
        probe.check(q, v, f"{where}, at the held target")
        q_away, v_away = random_state(model, rng)  # the target stays where hold() put it
        largest = max(largest, probe.check(q_away, v_away, f"{where}, away from the held target"))
    return largest
