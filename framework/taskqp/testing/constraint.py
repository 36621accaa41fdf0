"""``check_constraint``: rows well formed, and satisfiable on their own, as the constraint gave them."""

from __future__ import annotations

from typing import Any

import numpy as np

from taskqp.constraints.base import Constraint, ConstraintRows
from taskqp.errors import SolverError
from taskqp.robot.model import RobotModel
from taskqp.robot.state import RobotState
from taskqp.solver.backends import SolverConfig
from taskqp.solver.qp import TaskQP
from taskqp.testing._common import build, fail, random_state, robot_model

TOLERANCE = 1e-6  # relative to max(1, |bound|): the solver's eps is 1e-8


def own_violation(rows: ConstraintRows, x: np.ndarray, joints: list[str]) -> tuple[float, str]:
    """The largest violation at q̈ = x of the rows *as the constraint gave them* (relative to
    max(1, |bound|)), and which bound or row it is."""
    cx = rows.matrix @ x if rows.rows and rows.matrix is not None else None
    sides = [
        (rows.lower, x, 1.0, "lower bound of joint"),
        (rows.upper, x, -1.0, "upper bound of joint"),
        (rows.row_lower, cx, 1.0, "row_lower of row"),
        (rows.row_upper, cx, -1.0, "row_upper of row"),
    ]
    worst, which = 0.0, ""
    for bound, value, sign, label in sides:
        if bound is None or value is None:
            continue
        gap = sign * (bound - value) / np.maximum(1.0, np.abs(bound))
        i = int(np.argmax(gap))
        if gap[i] > worst:
            index = f"{i} ({joints[i]})" if value is x else str(i)
            worst, which = float(gap[i]), f"{label} {index} ({bound[i]:.6g}, q̈ gives {value[i]:.6g})"
    return worst, which


def check_constraint(
    type_name: str | type[Constraint],
    params: dict[str, Any],
    robot: str | RobotModel,
    *,
    timestep: float = 0.01,
    samples: int = 20,
    seed: int = 0,
) -> None:
    """Rows well formed (≤ max_rows, shapes, no NaN, non-empty bounds); a QP with only this
    constraint (min ‖q̈‖²) is solved and its q̈ satisfies the constraint's OWN bounds and rows, as
    returned (not the problem after the QP relaxed rows to the box's reach); points past a bound or a
    row are detected by the assembled problem. States are drawn near the default posture (± 10 % of each
    joint's range), where a constraint on its own must be satisfiable."""
    model = robot_model(robot)
    cls, cfg = build("constraints", type_name, params)
    name = cfg.type
    assert issubclass(cls, Constraint), (
        f"{cls.__name__} does not derive from taskqp.constraints.base.Constraint"
    )
    constraint = cls(cfg, model, timestep)
    rng = np.random.default_rng(seed)
    state = RobotState(model)
    joints = model.joint_names
    qp = TaskQP([], [constraint], model.nv, SolverConfig(regularization=1.0))  # min ‖q̈‖²
    for k in range(samples):
        where = f"sample {k} of seed {seed}"
        q, v = random_state(model, rng, spread=0.1)
        state.update(q, v)
        constraint.reset(state)
        problem = qp.build(state)
        rows = qp.constraint_rows[0]
        if rows.rows > constraint.max_rows:
            raise fail(name, "max_rows", f"{rows.rows} rows > max_rows {constraint.max_rows}", where)
        for what in ("lower", "upper", "row_lower", "row_upper", "matrix"):
            value = getattr(rows, what)
            if value is not None and np.any(np.isnan(value)):
                raise fail(name, "NaN", f"{what} has NaN at index {int(np.argmax(np.isnan(value)))}", where)
        if rows.rows and (rows.matrix is None or rows.matrix.shape != (rows.rows, model.nv)):
            shape = None if rows.matrix is None else rows.matrix.shape
            raise fail(name, "shapes", f"matrix is {shape}, expected ({rows.rows}, {model.nv})", where)
        if rows.lower is not None and rows.upper is not None and np.any(rows.lower > rows.upper):
            i = int(np.argmax(rows.lower - rows.upper))
            detail = f"joint {i} ({joints[i]}): lower {rows.lower[i]:.6g} > upper {rows.upper[i]:.6g}"
            raise fail(name, "empty bounds", detail, where)
        try:
            x = qp.solve_built(problem)
        except SolverError as exc:
            raise fail(
                name, "solvable alone", f"a QP with only this constraint fails: {exc}", where
            ) from None
        worst, which = own_violation(rows, x, joints)
        if worst > TOLERANCE:
            relaxed = (
                f"; the QP relaxed {qp.relaxed_rows} of its rows to the bounds' reach"
                if qp.relaxed_rows
                else ""
            )
            detail = f"the solution violates the {which} by {worst:.3g} (relative){relaxed}"
            raise fail(name, "own rows satisfiable", detail, where)
        if rows.upper is not None and np.any(rows.upper < 1e19):
            i = int(np.argmin(rows.upper))
            past = x.copy()
            past[i] = rows.upper[i] + 1.0
            if problem.violation(past) < 1.0 - 1e-9:
                raise fail(
                    name,
                    "bounds reach the QP",
                    f"q̈ 1 past the upper bound of joint {i} ({joints[i]}) passes",
                    where,
                )
        if rows.rows:
            assert rows.matrix is not None and rows.row_lower is not None
            i = int(np.argmax(rows.row_lower))
            if rows.row_lower[i] > -1e19 and np.any(rows.matrix[i]):
                direction = rows.matrix[i] / np.dot(rows.matrix[i], rows.matrix[i])
                past = x + (rows.row_lower[i] - rows.matrix[i] @ x - 1.0) * direction
                if problem.violation(past) < 1.0 - 1e-6:
                    raise fail(name, "rows reach the QP", f"q̈ 1 below row_lower of row {i} passes", where)
