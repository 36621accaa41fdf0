"""The contract kit: checks any task, constraint, plugin or robot module must pass.

Third-party authors call these from their own pytest suites; taskqp's built-ins are tested with
exactly the same functions. Each raises ``AssertionError`` with a message saying what broke.

    from taskqp.testing import check_task
    def test_my_task():
        check_task("my_task", {"frame": "l_wrist"}, robot="pepper")
"""

from __future__ import annotations

import json
import math
from typing import Any

import numpy as np

from taskqp.config import controller_schema, validate_entry
from taskqp.constraints.base import Constraint
from taskqp.controller import Controller
from taskqp.plugin import Plugin
from taskqp.robot.model import RobotModel, load_robot
from taskqp.robot.state import RobotState
from taskqp.solver.backends import SolverConfig
from taskqp.solver.qp import TaskQP
from taskqp.tasks.base import Task

__all__ = ["check_constraint", "check_plugin", "check_robot_module", "check_task"]


def _robot(robot: str | RobotModel) -> RobotModel:
    return robot if isinstance(robot, RobotModel) else load_robot(robot)


def _random_state(
    robot: RobotModel, rng: np.random.Generator, spread: float = 1.0
) -> tuple[np.ndarray, np.ndarray]:
    """Uniform within the limits (spread 1), or within ± spread × range around the default posture,
    with velocities up to spread × the limit (at most 2 rad/s)."""
    if spread >= 1.0:
        q = robot.random_configuration(rng, margin=0.05)
    else:
        span = robot.limits.upper - robot.limits.lower
        q = np.clip(
            robot.default_q + rng.uniform(-spread, spread, robot.nv) * span,
            robot.limits.lower,
            robot.limits.upper,
        )
    v = rng.uniform(-1.0, 1.0, robot.nv) * np.minimum(robot.limits.velocity, 2.0) * min(spread, 1.0)
    return q, v


def _build(kind: str, kind_or_class: str | type, params: dict[str, Any]) -> tuple[type, Any]:
    """(class, validated config) from a registered type name, or directly from a class."""
    if isinstance(kind_or_class, str):
        return validate_entry(kind, {"type": kind_or_class, **params}, file=None, loc=(kind,))
    cls: Any = kind_or_class
    return cls, cls.Config.model_validate({"type": cls.__name__, **params})


def check_task(
    type_name: str | type[Task],
    params: dict[str, Any],
    robot: str | RobotModel,
    *,
    samples: int = 5,
    seed: int = 0,
    step: float = 1e-6,
    tolerance: float = 1e-5,
) -> None:
    """Dimensions, J and J̇q̇ against finite differences, and the rows' formula, at random states.

    J is checked as the derivative of the error at q where the target is the current value (e = 0,
    where every error definition's derivative is exactly J); J̇q̇ as d/dt (J q̇) along q(t) = q + t q̇.
    """
    model = _robot(robot)
    cls, cfg = _build("tasks", type_name, params)
    type_name = cfg.type
    assert issubclass(cls, Task), f"{cls.__name__} does not derive from taskqp.tasks.base.Task"
    rng = np.random.default_rng(seed)
    state = RobotState(model)
    nv = model.nv
    for _ in range(samples):
        task = cls(cfg, model)
        q, v = _random_state(model, rng)
        state.update(q, v)
        task.reset(state)
        task.update(state)  # with the configured targets: shapes and finiteness
        dim = task.dim
        for name, shape in (
            ("error", (dim,)),
            ("jacobian", (dim, nv)),
            ("jdot_qdot", (dim,)),
            ("A", (dim, nv)),
            ("b", (dim,)),
        ):
            value = getattr(task, name)
            assert value.shape == shape, f"{type_name}: {name} has shape {value.shape}, expected {shape}"
            assert np.all(np.isfinite(value)), f"{type_name}: {name} is not finite"
        task.hold(state)
        task.update(state)
        assert np.allclose(task.error, 0.0, atol=1e-9), f"{type_name}: hold() did not make the error zero"
        J, drift = task.jacobian.copy(), task.jdot_qdot.copy()

        def at(qq: np.ndarray, what: str, t: Task = task, vv: np.ndarray = v) -> np.ndarray:
            state.update(qq, vv)
            t.compute(state)
            return np.array(getattr(t, what) if what != "Jv" else t.jacobian @ vv)

        direction = rng.normal(size=nv)
        fd_j = (at(q + step * direction, "error") - at(q - step * direction, "error")) / (2 * step)
        err = np.max(np.abs(fd_j - J @ direction)) / max(1.0, np.max(np.abs(J @ direction)))
        assert err < tolerance, f"{type_name}: Jacobian disagrees with finite differences by {err:.3g}"
        fd_d = (at(q + step * v, "Jv") - at(q - step * v, "Jv")) / (2 * step)
        err = np.max(np.abs(fd_d - drift)) / max(1.0, np.max(np.abs(drift)))
        assert err < tolerance, f"{type_name}: J̇q̇ disagrees with finite differences by {err:.3g}"
        # Rows: A = √w W J, b = √w W (−K e − D ė + a_ref − J̇q̇), D = 2√K unless given.
        state.update(q, v)
        task.update(state)
        if cfg.damping is None:
            assert math.isclose(task.damping, 2 * math.sqrt(task.stiffness)), f"{type_name}: default damping"
        scale = math.sqrt(task.weight) * task.dim_weight
        expected_b = scale * (
            -task.stiffness * task.error
            - task.damping * (task.jacobian @ v - task.ref_velocity)
            + task.ref_acceleration
            - task.jdot_qdot
        )
        assert np.allclose(task.A, scale[:, None] * task.jacobian), f"{type_name}: A ≠ √w W J"
        assert np.allclose(task.b, expected_b), f"{type_name}: b ≠ √w W (a* − J̇q̇)"


def check_constraint(
    type_name: str | type[Constraint],
    params: dict[str, Any],
    robot: str | RobotModel,
    *,
    timestep: float = 0.01,
    samples: int = 20,
    seed: int = 0,
) -> None:
    """Rows well formed; a QP with only this constraint finds a point satisfying them; past a bound
    or a row, the violation is detected. States are drawn near the default posture (± 10 % of each
    joint's range), where a constraint on its own must be satisfiable."""
    model = _robot(robot)
    cls, cfg = _build("constraints", type_name, params)
    type_name = cfg.type
    assert issubclass(cls, Constraint), (
        f"{cls.__name__} does not derive from taskqp.constraints.base.Constraint"
    )
    constraint = cls(cfg, model, timestep)
    rng = np.random.default_rng(seed)
    state = RobotState(model)
    qp = TaskQP([], [constraint], model.nv, SolverConfig(regularization=1.0))  # min ‖q̈‖²
    for _ in range(samples):
        q, v = _random_state(model, rng, spread=0.1)
        state.update(q, v)
        constraint.reset(state)
        problem = qp.build(state)
        rows = qp.constraint_rows[0]
        assert rows.rows <= constraint.max_rows, (
            f"{type_name}: {rows.rows} rows > max_rows {constraint.max_rows}"
        )
        for name in ("lower", "upper", "row_lower", "row_upper", "matrix"):
            value = getattr(rows, name)
            if value is not None:
                assert not np.any(np.isnan(value)), f"{type_name}: {name} has NaN"
        if rows.rows:
            assert rows.matrix is not None and rows.matrix.shape == (rows.rows, model.nv), (
                f"{type_name}: shape"
            )
        assert np.all(problem.lower <= problem.upper), f"{type_name}: empty bounds"
        x = qp.solve_built(problem)
        assert problem.violation(x) < 1e-6, (
            f"{type_name}: feasible solution violates rows by {problem.violation(x)}"
        )
        if rows.upper is not None and np.any(rows.upper < 1e19):
            i = int(np.argmin(rows.upper))
            past = x.copy()
            past[i] = rows.upper[i] + 1.0
            assert problem.violation(past) >= 1.0 - 1e-9, f"{type_name}: a point past a bound is not detected"
        if rows.rows:
            assert rows.matrix is not None and rows.row_lower is not None
            k = int(np.argmax(rows.row_lower))
            if rows.row_lower[k] > -1e19 and np.any(rows.matrix[k]):
                direction = rows.matrix[k] / np.dot(rows.matrix[k], rows.matrix[k])
                past = x + (rows.row_lower[k] - rows.matrix[k] @ x - 1.0) * direction
                assert problem.violation(past) >= 1.0 - 1e-6, (
                    f"{type_name}: a point past a row is not detected"
                )


def check_plugin(
    type_name: str | type[Plugin],
    params: dict[str, Any],
    controller: dict[str, Any],
    *,
    steps: int = 50,
    tolerance: float = 1e-12,
) -> None:
    """Configure from YAML (and from its own dump, round trip), run, reset twice, the same motion from
    two controllers built alike (within ``tolerance``, rad: solvers are deterministic only to rounding);
    a registered type appears in the exported JSON Schema. ``controller`` is a controller YAML mapping
    (kinematic interface by default) without the plugin."""
    from taskqp.config import ControllerConfig

    cls, cfg = _build("plugins", type_name, params)
    name = cfg.type
    assert issubclass(cls, Plugin), f"{cls.__name__} does not derive from taskqp.plugin.Plugin"
    dumped = cfg.model_dump(mode="json", exclude_none=True)
    again = cls.Config.model_validate(dumped)
    assert again == cfg, f"{name}: config does not survive a YAML round trip ({cfg} → {again})"
    assert not controller.get("plugins"), (
        "pass the controller without plugins: check_plugin adds the one checked"
    )
    config = ControllerConfig.model_validate(controller)
    runs = []
    for _ in range(2):
        ctrl = Controller(config)
        plugin = cls(cfg, ctrl)
        ctrl.plugins.append(plugin)
        ctrl.start()
        plugin.reset(ctrl)
        plugin.reset(ctrl)  # twice must be harmless
        trajectory = []
        for _ in range(steps):
            ctrl.step()
            trajectory.append(ctrl.q_d.copy())
        values = plugin.log_values()
        assert all(isinstance(v, float | int) for v in values.values()), f"{name}: log_values not scalars"
        ctrl.stop()
        runs.append(np.array(trajectory))
    gap = float(np.max(np.abs(runs[0] - runs[1])))
    assert gap <= tolerance, f"{name}: two runs from the same config differ by {gap:.3g} rad"
    if isinstance(type_name, str):
        assert f'"const": "{name}"' in json.dumps(controller_schema()), (
            f"{name}: missing from the JSON Schema"
        )


def check_robot_module(name_or_path: str) -> None:
    """Loads; limits ordered and finite where positions are; default posture inside the limits;
    frames exist; no self-collision pair closer than its safety distance at the default posture."""
    import pinocchio as pin

    from taskqp.constraints.self_collision import SelfCollisionConfig

    robot = load_robot(name_or_path)
    lim = robot.limits
    assert robot.nv == len(robot.joint_names) > 0
    assert np.all(lim.lower < lim.upper), "lower limits must be below upper limits"
    assert np.all(lim.acceleration > 0) and np.all(lim.velocity > 0) and np.all(lim.effort > 0)
    assert np.all((robot.default_q >= lim.lower) & (robot.default_q <= lim.upper)), (
        "default posture outside limits"
    )
    for frame in robot.module.frames:
        robot.frame_id(frame)
    state = RobotState(robot)
    geom, gdata = state.geometry()
    pin.computeDistances(geom, gdata)
    default_safety = SelfCollisionConfig(type="self_collision").safety_distance
    for pair in robot.collision_pairs:
        d = gdata.distanceResults[pair.geometry_pair_index].min_distance
        safety = pair.safety_distance if pair.safety_distance is not None else default_safety
        assert d > safety, (
            f"{pair.body1}–{pair.body2} at {d:.4f} m at the default posture (safety {safety} m)"
        )
