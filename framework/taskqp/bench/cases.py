"""The benchmark cases and the timed controller run.

Every case is posture + one frame task + ``joint_limits`` (+ ``self_collision`` over the first N
geometry pairs of the robot module's list), the frame target moving along a Lissajous curve, the
kinematic interface (in process) and a Parquet log in the output folder, as a user would run it. The
run records each step's state, QP and solution, so that :mod:`taskqp.bench.floor` and
:mod:`taskqp.bench.backends` replay exactly that trajectory.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from taskqp.bench.floor import Floor, FloorReplay
from taskqp.config import ControllerConfig
from taskqp.controller import STAGES, Controller
from taskqp.registry import registry
from taskqp.robot.model import RobotModel
from taskqp.robot.module import CollisionPair, RobotModule, load_robot_module
from taskqp.solver.problem import QPProblem

PEPPER_ARM = ("LShoulderPitch", "LShoulderRoll", "LElbowYaw", "LElbowRoll")

# Plugins the pepper_full case adds once they are registered (the issue's "with the contact observer
# and compliance"): type → config. Until then the case runs without them and bench.json says so. The
# observer is the raw-threshold one unless `taskqp bench --observer-models DIR` gives trained models.
PEPPER_FULL_PLUGINS: dict[str, dict[str, Any]] = {
    "contact_observer": {"type": "contact_observer", "kind": "raw", "joints": list(PEPPER_ARM)},
    "compliance": {"type": "compliance"},
}


@dataclass(frozen=True)
class Motion:
    """Target position p(t) = centre + amplitude · sin(ω t + phase), per world axis (m, rad/s, rad)."""

    centre: tuple[float, float, float] | None  # None: such that p(0) is the frame's position at start
    amplitude: tuple[float, float, float]
    omega: tuple[float, float, float]
    phase: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def at(self, start: np.ndarray, t: float) -> np.ndarray:
        amplitude, phase = np.array(self.amplitude), np.array(self.phase)
        centre = start - amplitude * np.sin(phase) if self.centre is None else np.array(self.centre)
        return centre + amplitude * np.sin(np.array(self.omega) * t + phase)


# Pepper: the left hand sweeps in front of the torso, close to the body (self-collision rows become
# active); panda/talos: a 5 cm circle in the world y-z plane at 0.1 m/s (as in anchors.md's peers).
NEAR_BODY = Motion(
    (0.15, 0.12, 0.80), (0.12, 0.12, 0.12), (0.01 / 0.012, 0.013 / 0.012, 0.007 / 0.012), (1.571, 0, 0)
)
CIRCLE = Motion(None, (0.0, 0.05, 0.05), (0.0, 2.0, 2.0), (0.0, 1.571, 0.0))


@dataclass(frozen=True)
class Case:
    name: str
    robot: str  # registered robot module
    frame: str
    task: str  # "position" or "transform"
    motion: Motion
    timestep: float  # s
    joints: tuple[str, ...] | None = None  # None: the module's
    pairs: int = 0  # self-collision geometry pairs (the first ones of the module's list)
    plugins: tuple[str, ...] = ()  # of PEPPER_FULL_PLUGINS, when registered
    peers: bool = False  # also run pink and TSID on it

    @property
    def dof_label(self) -> str:
        return "arm" if self.joints else "all"


def all_cases() -> list[Case]:
    """The issue's cases: pepper arm and all joints, panda, talos; 0 / 10 / 30 pairs where there are."""
    cases = []
    for pairs in (0, 10):
        cases.append(
            Case(
                f"pepper_arm_{pairs}pairs",
                "pepper",
                "l_wrist",
                "position",
                NEAR_BODY,
                0.012,
                PEPPER_ARM,
                pairs,
            )
        )
    for pairs in (0, 10, 22):  # pepper's module has 22 pairs
        cases.append(
            Case(f"pepper_all_{pairs}pairs", "pepper", "l_wrist", "position", NEAR_BODY, 0.012, None, pairs)
        )
    cases.append(
        Case(
            "pepper_full",
            "pepper",
            "l_wrist",
            "position",
            NEAR_BODY,
            0.012,
            None,
            10,
            tuple(PEPPER_FULL_PLUGINS),
        )
    )
    for robot, hand, counts in (("panda", "panda_hand", (10, 30)), ("talos", "gripper_left_base_link", (8,))):
        cases.append(Case(f"{robot}_posture_se3_limits", robot, hand, "transform", CIRCLE, 0.005, peers=True))
        for pairs in counts:  # talos' module has 8 pairs
            cases.append(
                Case(
                    f"{robot}_posture_se3_limits_{pairs}pairs",
                    robot,
                    hand,
                    "transform",
                    CIRCLE,
                    0.005,
                    pairs=pairs,
                )
            )
    return cases


def case_module(case: Case) -> RobotModule:
    """The robot module with the case's joints and exactly ``case.pairs`` geometry pairs.

    Link pairs are taken in the module's order (for ``auto`` modules, as the full model resolved them)
    while their geometry pairs fit; pairs both of whose links are locked are left out."""
    module = load_robot_module(case.robot)
    if case.joints is not None:
        module = module.model_copy(update={"joints": list(case.joints)})
    links: list[tuple[str, str]] = []
    count: dict[tuple[str, str], int] = {}
    full = RobotModel(module)
    for spec in full.collision_pairs:
        key = (spec.body1, spec.body2)
        if key not in count:
            links.append(key)
            count[key] = 0
        count[key] += 1
    moving = _moving_links(full)
    chosen, total = [], 0
    for key in links:
        if total + count[key] <= case.pairs and (key[0] in moving or key[1] in moving):
            chosen.append(key)
            total += count[key]
    if total != case.pairs:
        raise ValueError(
            f"{case.name}: {case.robot} has no {case.pairs} geometry pairs to choose (got {total})"
        )
    own = {(p.body1, p.body2): p for p in module.self_collision.pairs}
    pairs = [own.get(key) or CollisionPair(body1=key[0], body2=key[1]) for key in chosen]
    return module.model_copy(
        update={"self_collision": module.self_collision.model_copy(update={"mode": "pairs", "pairs": pairs})}
    )


def _moving_links(robot: RobotModel) -> set[str]:
    """Links moved by a controlled joint."""
    model = robot.model
    return {f.name for f in model.frames if f.parentJoint > 0}


def controller_config(
    case: Case, log_path: str | None, observer_models: str | None = None
) -> tuple[ControllerConfig, list[str]]:
    """The case's controller config, and the optional plugins it wanted but are not registered.

    ``observer_models``: a model directory (``taskqp observer train``) for the contact observer."""
    tasks: list[dict[str, Any]] = [
        {"type": "posture", "stiffness": 10.0, "weight": 1e-3 if case.task == "transform" else 1.0}
    ]
    if case.task == "transform":  # the peers' problem: full 6-D hand task, posture at weight 1e-3
        tasks.append(
            {"type": "transform", "name": "hand", "frame": case.frame, "stiffness": 400.0, "weight": 1.0}
        )
    else:
        tasks.append(
            {"type": "position", "name": "hand", "frame": case.frame, "stiffness": 20.0, "weight": 50.0}
        )
    constraints: list[dict[str, Any]] = [{"type": "joint_limits"}]
    if case.pairs:
        constraints.append({"type": "self_collision"})
    available = registry("plugins")
    plugins = [dict(PEPPER_FULL_PLUGINS[p]) for p in case.plugins if p in available]
    for plugin in plugins:
        if plugin["type"] == "contact_observer" and observer_models is not None:
            plugin.update(kind="xgboost", models=observer_models)
            del plugin["joints"]  # the model card's
    missing = [p for p in case.plugins if p not in available]
    config = ControllerConfig.model_validate(
        {
            "robot": case.robot,
            "timestep": case.timestep,
            "tasks": tasks,
            "constraints": constraints,
            "plugins": plugins,
            "log": {"path": log_path},
        }
    )
    return config, missing


@dataclass
class Recording:
    """What one step saw and produced, for the replays."""

    q: list[np.ndarray] = field(default_factory=list)  # rad, the state the QP was built at
    v: list[np.ndarray] = field(default_factory=list)  # rad/s
    problems: list[QPProblem] = field(default_factory=list)
    qddot: list[np.ndarray] = field(default_factory=list)  # rad/s², the controller's solution
    solved: list[bool] = field(default_factory=list)  # False: the QP failed and the controller held
    q_next: list[np.ndarray] = field(default_factory=list)  # rad, after integration (RNEA's input)
    v_next: list[np.ndarray] = field(default_factory=list)


@dataclass
class CaseRun:
    case: Case
    robot: RobotModel
    config: ControllerConfig
    step_us: np.ndarray
    stages_us: dict[str, np.ndarray]
    hand_error_m: float  # mean over the last 90 % of the steps
    solver_failures: int
    missing_plugins: list[str]
    recording: Recording
    floor: Floor


def hand_target(case: Case, start: pin.SE3, t: float) -> pin.SE3:
    target = start.copy()
    target.translation = case.motion.at(start.translation, t)
    return target


def run_case(
    case: Case, steps: int, out: Path, robot: RobotModel | None = None, observer_models: str | None = None
) -> CaseRun:
    """``steps`` timed controller steps along the case's motion, each recorded (untimed) and replayed
    at once by the floor."""
    robot = robot or RobotModel(case_module(case))
    log = out / "logs" / f"{case.name}.parquet"
    config, missing = controller_config(case, str(log), observer_models)
    ctrl = Controller(config, robot=robot)
    ctrl.start()
    hand = ctrl.tasks["hand"]
    fid = robot.frame_id(case.frame)
    start = ctrl.state.frame_placement(fid).copy()
    fk = robot.model.createData()
    step_us = np.zeros(steps)
    stages = {s: np.zeros(steps) for s in STAGES}
    errors = np.zeros(steps)
    rec = Recording()
    floor = FloorReplay(robot, case.frame, case.pairs > 0, config.solver)
    clock = time.perf_counter_ns
    try:
        for k in range(steps):
            target = hand_target(case, start, k * case.timestep)
            hand.set_target(target)  # type: ignore[attr-defined]
            t0 = clock()
            ctrl.step()
            step_us[k] = (clock() - t0) * 1e-3
            timings = ctrl.timings  # derived from the step's clock readings when read: once
            for s in STAGES:
                stages[s][k] = timings[s]
            rec.q.append(ctrl.state.q.copy())
            rec.v.append(ctrl.state.v.copy())
            rec.problems.append(ctrl.qp.problem.copy())
            rec.qddot.append(ctrl.qddot_d.copy())
            rec.solved.append(not ctrl.solver_failed)
            rec.q_next.append(ctrl.q_d.copy())
            rec.v_next.append(ctrl.qdot_d.copy())
            floor.step(
                rec.q[-1],
                rec.v[-1],
                rec.problems[-1],
                rec.qddot[-1],
                rec.q_next[-1],
                rec.v_next[-1],
                rec.solved[-1],
            )
            pin.framesForwardKinematics(robot.model, fk, ctrl.q_d)
            errors[k] = np.linalg.norm(fk.oMf[fid].translation - target.translation)
    finally:
        ctrl.stop()
    return CaseRun(
        case,
        robot,
        config,
        step_us,
        stages,
        float(np.mean(errors[steps // 10 :])),
        ctrl.solver_failures,
        missing,
        rec,
        floor.result(),
    )
