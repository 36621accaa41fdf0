"""The honest floor: the library calls a step cannot avoid, on the same trajectory.

For each step of a case, right after the controller took it (so that both see the same load on a
shared machine), timed together:

* pinocchio kinematics at the step's (q, q̇): forward kinematics with q̈ = 0, joint Jacobians, frame
  placements, the hand frame's Jacobian and drift acceleration;
* coal: geometry placements and the distances of the case's pairs (when it has any);
* the solver library on that step's own QP (H, g, bounds, rows as the controller built them), one
  persistent object warm-started from the previous step's result, as the controller's backend does;
* pinocchio RNEA at the integrated state.

The replayed solutions must equal the controller's (``solution_gap``): that is what makes the floor
the same trajectory's, not a frozen problem re-solved on its own answer.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from taskqp.robot.model import RobotModel
from taskqp.solver.backends import SolverConfig, proxsuite_data, proxsuite_settings
from taskqp.solver.problem import QPProblem

Solve = Callable[[QPProblem], np.ndarray]


def _proxsuite_solver(cfg: SolverConfig) -> Solve:
    """One dense proxQP object, updated and warm-started; as the backend: capped runs, one cold retry
    after a failed warm run, and a cold start after a failed solve."""
    import proxsuite

    px = proxsuite.proxqp
    warm = px.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
    kept: list[Any] = []

    def attempt(p: QPProblem) -> bool:
        if not kept:
            qp = px.dense.QP(p.n, 0, p.m, True)
            qp.settings.eps_abs = cfg.eps_abs
            qp.settings.eps_rel = 0.0
            for key, value in proxsuite_settings(cfg.max_iterations // 2).items():
                setattr(qp.settings, key, value)
            qp.settings.verbose = False
            qp.init(*proxsuite_data(p))
            kept.append(qp)
        else:
            kept[0].settings.initial_guess = warm
            kept[0].update(*proxsuite_data(p))
        kept[0].solve()
        return bool(kept[0].results.info.status == px.QPSolverOutput.PROXQP_SOLVED)

    def solve(p: QPProblem) -> np.ndarray:
        was_warm = bool(kept)
        ok = attempt(p)
        if not ok and was_warm:
            kept.clear()
            ok = attempt(p)
        qp = kept[0]
        if not ok:
            kept.clear()
        return np.asarray(qp.results.x)

    return solve


def _daqp_solver(cfg: SolverConfig) -> Solve:
    """``daqp.solve`` on the bounds stacked as DAQP takes them; the active set carries over."""
    import daqp

    kept: list[np.ndarray] = []

    def solve(p: QPProblem) -> np.ndarray:
        if not kept:
            kept.append(np.zeros(p.n + p.m, dtype=np.int32))
        sense = kept[0]
        upper, lower = np.concatenate([p.upper, p.row_upper]), np.concatenate([p.lower, p.row_lower])
        x, _, flag, info = daqp.solve(
            p.H, p.g, p.C, upper, lower, sense, primal_tol=cfg.eps_abs, iter_limit=cfg.max_iterations
        )
        sense[:] = 0
        if flag in (1, 2):
            lam = info["lam"]
            sense[lam > 0] = 1
            sense[lam < 0] = 3
        return np.asarray(x)

    return solve


SOLVERS: dict[str, Callable[[SolverConfig], Solve]] = {"proxsuite": _proxsuite_solver, "daqp": _daqp_solver}


@dataclass
class Floor:
    step_us: np.ndarray
    stages_us: dict[str, np.ndarray]  # kinematics, distances, solve, dynamics
    solution_gap: float  # rad/s², largest |q̈_replay − q̈_controller| over the steps the controller solved


class FloorReplay:
    """:meth:`step` replays the controller's step k from what it recorded (state, QP, solution)."""

    STAGES = ("kinematics", "distances", "solve", "dynamics")

    def __init__(self, robot: RobotModel, frame: str, pairs: bool, solver: SolverConfig) -> None:
        self.model, self.data = robot.model, robot.model.createData()
        self.dyn = robot.model.createData()
        self.fid = robot.frame_id(frame)
        self.geom = robot.geometry_model if pairs else None
        self.gdata = robot.geometry_data() if self.geom is not None else None  # as the constraint queries
        self.solve = SOLVERS[solver.backend](solver)
        self.zero = np.zeros(robot.nv)
        self.stages: dict[str, list[float]] = {s: [] for s in self.STAGES}
        self.gap = 0.0

    def step(
        self,
        q: np.ndarray,
        v: np.ndarray,
        problem: QPProblem,
        qddot: np.ndarray,
        q_next: np.ndarray,
        v_next: np.ndarray,
        solved: bool = True,
    ) -> None:
        """Replay one step: the state (q, v) the QP was built at, its QP and solution, the next state."""
        model, data, lwa = self.model, self.data, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        clock = time.perf_counter_ns
        t0 = clock()
        pin.forwardKinematics(model, data, q, v, self.zero)
        pin.computeJointJacobians(model, data)
        pin.updateFramePlacements(model, data)
        pin.getFrameJacobian(model, data, self.fid, lwa)
        pin.getFrameClassicalAcceleration(model, data, self.fid, lwa)
        t1 = clock()
        if self.geom is not None:
            pin.updateGeometryPlacements(model, data, self.geom, self.gdata)
            pin.computeDistances(self.geom, self.gdata)
        t2 = clock()
        x = self.solve(problem)
        t3 = clock()
        pin.rnea(model, self.dyn, q_next, v_next, qddot)
        t4 = clock()
        for name, a, b in zip(self.STAGES, (t0, t1, t2, t3), (t1, t2, t3, t4), strict=True):
            self.stages[name].append((b - a) * 1e-3)
        if solved:  # where the controller held, its q̈ (zero) is not the solver's answer
            self.gap = max(self.gap, float(np.max(np.abs(np.clip(x, problem.lower, problem.upper) - qddot))))

    def result(self) -> Floor:
        stages = {s: np.array(t) for s, t in self.stages.items()}
        return Floor(np.sum(list(stages.values()), axis=0), stages, self.gap)
