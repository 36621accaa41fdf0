"""Backends agree; a failed solve raises SolverError with the problem; the controller holds."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from taskqp.config import ControllerConfig
from taskqp.constraints.base import Constraint, ConstraintConfig, ConstraintRows
from taskqp.controller import Controller
from taskqp.errors import SolverError
from taskqp.robot.state import RobotState
from taskqp.solver.backends import SolverConfig, make_backend
from taskqp.solver.problem import QPProblem
from taskqp.solver.qp import RelaxationWarning, TaskQP
from tests.conftest import robot


def pepper_controller(backend: str) -> Controller:
    config = ControllerConfig.model_validate(
        {
            "robot": "pepper",
            "solver": {"backend": backend},
            "tasks": [
                {"type": "posture", "stiffness": 20.0, "target": {"LShoulderPitch": -0.5, "RElbowRoll": 1.2}},
                {"type": "position", "frame": "r_wrist", "position": [0.25, -0.2, 0.85], "weight": 10.0},
            ],
            "constraints": [{"type": "joint_limits"}, {"type": "self_collision"}],
        }
    )
    return Controller(config, robot=robot("pepper"))


@pytest.mark.parametrize("backend", ["daqp", "qpsolvers:daqp", "quadprog"])
def test_backends_give_the_same_motion(backend: str) -> None:
    reference, other = pepper_controller("proxsuite"), pepper_controller(backend)
    reference.start()
    other.start()
    for _ in range(100):
        reference.step()
        other.step()
        assert np.allclose(reference.qddot_d, other.qddot_d, atol=1e-5, rtol=1e-5)
    assert reference.solver_failures == other.solver_failures == 0


class Impossible(Constraint):
    """q̈₀ ≥ 1 and q̈₀ ≤ −1 as two rows: infeasible."""

    max_rows = 2

    def update(self, state: RobotState) -> ConstraintRows:
        row = np.zeros((2, self.robot.nv))
        row[:, 0] = 1.0
        return ConstraintRows(matrix=row, row_lower=np.array([1.0, -1e20]), row_upper=np.array([1e20, -1.0]))


@pytest.mark.parametrize("backend", ["proxsuite", "daqp", "quadprog"])
def test_infeasible_problem_raises_with_problem(backend: str) -> None:
    model = robot("panda")
    qp = TaskQP(
        [],
        [Impossible(ConstraintConfig(type="impossible"), model, 0.01)],
        model.nv,
        SolverConfig(backend=backend),
    )
    with pytest.raises(SolverError) as err:
        qp.solve(RobotState(model))
    assert err.value.problem is not None and err.value.problem.m == 2


def test_controller_holds_on_failure() -> None:
    ctrl = pepper_controller("proxsuite")
    ctrl.start()
    for _ in range(10):
        ctrl.step()
    held = ctrl.q_d.copy()
    ctrl.qp.constraints.append(Impossible(ConstraintConfig(type="impossible"), ctrl.robot, ctrl.dt))
    ctrl.qp = TaskQP(ctrl.qp.tasks, ctrl.qp.constraints, ctrl.robot.nv, ctrl.config.solver)
    for _ in range(3):
        ctrl.step()
    assert ctrl.solver_failed and ctrl.solver_failures == 3 and ctrl.last_error is not None
    assert np.array_equal(ctrl.q_d, held) and not np.any(ctrl.qdot_d)


class Unreachable(Constraint):
    """q̈₀ ≥ 1000 rad/s²: more than pepper's acceleration limit allows."""

    max_rows = 1

    def update(self, state: RobotState) -> ConstraintRows:
        row = np.zeros((1, self.robot.nv))
        row[0, 0] = 1.0
        return ConstraintRows(matrix=row, row_lower=np.array([1000.0]), row_upper=np.array([1e20]))


@pytest.mark.parametrize("backend", ["proxsuite", "daqp"])
def test_a_row_beyond_the_box_asks_for_the_most_the_box_allows(backend: str) -> None:
    from taskqp.constraints.joint_limits import JointLimits, JointLimitsConfig

    model = robot("pepper")
    limits = JointLimits(JointLimitsConfig(type="joint_limits"), model, 0.012)
    unreachable = Unreachable(ConstraintConfig(type="unreachable"), model, 0.012)
    qp = TaskQP([], [limits, unreachable], model.nv, SolverConfig(backend=backend))
    with pytest.warns(RelaxationWarning):
        x = qp.solve(RobotState(model))
    assert qp.relaxed_rows == 1
    assert x[0] == pytest.approx(qp.problem.upper[0], abs=1e-6)  # the box's edge, as close as it gets


def test_starting_inside_the_safety_distance_holds_the_pairs() -> None:
    """With a 5 cm margin, pepper's default posture has pairs inside d_s: the QP stays feasible and
    no pair comes closer while a posture task moves the arms."""
    config = ControllerConfig.model_validate(
        {
            "robot": "pepper",
            "tasks": [
                {
                    "type": "posture",
                    "stiffness": 20.0,
                    "target": {"LShoulderRoll": 0.6, "RShoulderRoll": -0.6},
                }
            ],
            "constraints": [{"type": "joint_limits"}, {"type": "self_collision", "margin": 0.05}],
        }
    )
    ctrl = Controller(config, robot=robot("pepper"))
    ctrl.start()
    ctrl.step()
    sc = ctrl.constraints["self_collision"]
    start = sc.distances.copy()
    inside = start < sc.d_s
    assert inside.any()
    worst = np.inf
    for _ in range(300):
        ctrl.step()
        worst = min(worst, float(np.min(sc.distances[inside] - start[inside])))
    assert ctrl.solver_failures == 0
    assert worst > -1e-3, worst  # held within GJK's millimetre, never pushed closer


def random_infeasible_problems(count: int, n: int = 15, m: int = 20) -> list[QPProblem]:
    """Badly scaled QPs (H's scale 1e-3–1e3, rows 1e-3–1, bounds up to 1e3) whose last two rows
    contradict each other by 1e-6–1: with proxsuite's default inner loop one took 1,972 iterations."""
    rng = np.random.default_rng(0)
    problems = []
    for _ in range(count):
        a = rng.normal(size=(n, n))
        H = a @ a.T * 10 ** rng.uniform(-3, 3) + 1e-6 * np.eye(n)
        g = rng.normal(size=n) * 10 ** rng.uniform(-2, 4)
        C = rng.normal(size=(m, n)) * 10 ** rng.uniform(-3, 0, size=(m, 1))
        lower = rng.normal(size=m) * 10 ** rng.uniform(0, 3)
        upper = np.full(m, 1e20)
        C[-1] = C[-2]
        lower[-1] = -1e20
        upper[-1] = lower[-2] - 10 ** rng.uniform(-6, 0)
        problems.append(QPProblem(H, g, np.full(n, -30.0), np.full(n, 30.0), C, lower, upper))
    return problems


@pytest.mark.parametrize("backend", ["proxsuite", "daqp"])
def test_the_iteration_cap_holds_on_infeasible_problems(backend: str) -> None:
    config = SolverConfig(backend=backend, max_iterations=60)
    worst = 0
    for problem in random_infeasible_problems(300):
        result = make_backend(config, problem.n, problem.m).solve(problem)
        assert not result.ok
        worst = max(worst, result.iterations)
    assert 0 < worst <= 60, worst


def test_quadprog_reports_its_iterations() -> None:
    """quadprog takes no cap (an exact dual active set; it stops after finitely many changes): its
    count is reported, so a log shows what it did."""
    model = robot("pepper")
    from taskqp.constraints.joint_limits import JointLimits, JointLimitsConfig

    limits = JointLimits(JointLimitsConfig(type="joint_limits"), model, 0.012)
    unreachable = Unreachable(ConstraintConfig(type="unreachable"), model, 0.012)
    with pytest.warns(RelaxationWarning):
        qp = TaskQP([], [limits, unreachable], model.nv, SolverConfig(backend="quadprog"))
        qp.solve(RobotState(model))
    assert qp.last is not None and qp.last.iterations >= 1


@pytest.mark.parametrize("backend", ["proxsuite", "daqp"])
def test_after_a_failure_the_next_solve_starts_cold(backend: str) -> None:
    """The solve after a failed one gives what a new backend gives on the same problem, and its warm
    start is gone after the failure (a failed iterate is no guess for the next problem)."""
    ctrl = pepper_controller(backend)
    ctrl.start()
    for _ in range(20):
        ctrl.step()
    good = ctrl.qp.problem.copy()
    used = ctrl.qp.backend
    good.upper[0] = used.solve(good).x[0] - 1.0  # an active bound: daqp keeps it as its warm start
    assert used.solve(good).ok and used.warm  # type: ignore[attr-defined]
    bad = good.copy()
    bad.C[:2] = 0.0
    bad.C[:2, 0] = 1.0
    bad.row_lower[:2], bad.row_upper[:2] = [1.0, -1e20], [1e20, -1.0]
    assert not used.solve(bad).ok
    assert not used.warm  # type: ignore[attr-defined]
    after = used.solve(good)
    fresh = make_backend(ctrl.config.solver, good.n, good.m).solve(good)
    assert after.ok and fresh.ok
    assert after.iterations == fresh.iterations
    assert np.array_equal(after.x, fresh.x)


def test_relaxation_warns_once_counts_and_can_be_an_error() -> None:
    from taskqp.constraints.joint_limits import JointLimits, JointLimitsConfig

    model = robot("pepper")

    def make(relaxation: str) -> TaskQP:
        limits = JointLimits(JointLimitsConfig(type="joint_limits"), model, 0.012)
        unreachable = Unreachable(ConstraintConfig(type="unreachable"), model, 0.012)
        return TaskQP([], [limits, unreachable], model.nv, SolverConfig(relaxation=relaxation))

    qp = make("warn")
    state = RobotState(model)
    with pytest.warns(RelaxationWarning, match="unreachable") as caught:
        for _ in range(3):
            qp.solve(state)
    assert len(caught) == 1
    assert qp.relaxed_rows == 1 and qp.relaxed_total == 3
    strict = make("error")
    with pytest.raises(SolverError, match=r"solver\.relaxation: error"):
        strict.solve(state)


@pytest.mark.parametrize("kind", ["orientation", "transform"])
def test_proxsuite_solves_a_task_only_qp_on_a_redundant_arm(kind: str) -> None:
    """Panda (7 joints) with one orientation or transform task and nothing else, the arm moving: along
    the task's null space H = AᵀA + λI curves only by λ, which proxsuite's default dual-infeasibility
    test (eps_dual_inf = 1e-4) took for no curvature: it called this bounded QP unbounded
    (PROXQP_DUAL_INFEASIBLE) on the very first solve of the orientation case."""
    model = robot("panda")
    config = ControllerConfig.model_validate(
        {
            "robot": "panda",
            "timestep": 0.0005,
            "tasks": [{"type": kind, "name": "hand", "frame": "panda_hand", "stiffness": 25.0}],
        }
    )
    ctrl = Controller(config, robot=model)
    ctrl.start()
    start = ctrl.state.frame_placement(model.frame_id("panda_hand"))
    target = start.copy()
    target.rotation = start.rotation @ pin.exp3(
        -2.5 * np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])
    )
    ctrl.tasks["hand"].set_target(target)  # type: ignore[attr-defined]
    ctrl.qdot_d[:] = [1.0, -0.8, 1.2, 0.6, -1.0, 0.8, 1.2]  # rad/s
    for _ in range(50):
        ctrl.step()
        assert ctrl.solver_failures == 0, ctrl.last_error
        p = ctrl.qp.problem  # no constraints: the optimum is H q̈ = −g, to proxsuite's eps_abs
        assert np.max(np.abs(p.H @ ctrl.qddot_d + p.g)) <= config.solver.eps_abs
