"""The control loop (the paper's Algorithm 1), one timed stage after another.

    read sensors → plugins.before → tasks/constraints at (q_d, q̇_d) → solve QP for q̈_d →
    integrate q̇_d += q̈_d dt, q_d += q̇_d dt → τ_d = RNEA at the (q_d, q̇_d) the QP was built at →
    plugins.after → write command → log

Open loop (the paper's setting, and mc_rtc's for position-controlled robots) updates the model at
the desired state; ``closed_loop`` resets q_d to the measured encoders before each solve. When the
QP fails, the controller holds the last command (q̇_d = q̈_d = 0), counts and flags the failure,
and tells the plugins; it never sends an unsolved command.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from operator import itemgetter
from pathlib import Path
from typing import Any

import numba
import numpy as np
import pinocchio as pin

from taskqp.config import ControllerConfig, load_controller_config, robot_reference, validate_entry
from taskqp.constraints.base import Constraint
from taskqp.datastore import DataStore
from taskqp.errors import ConfigError, SolverError, TaskqpError
from taskqp.interfaces.base import Command, RobotInterface, Sensors
from taskqp.log import ParquetLog
from taskqp.plugin import Plugin
from taskqp.robot.model import RobotModel, load_robot
from taskqp.robot.state import RobotState
from taskqp.solver.qp import ACTIVE, LOG_TYPES, TaskQP, _log_scalars
from taskqp.tasks.base import Task
from taskqp.yamlio import require_finite

_log = logging.getLogger("taskqp.controller")

STAGES = (
    "read",
    "before",
    "kinematics",
    "assemble",
    "solve",
    "integrate",
    "dynamics",
    "after",
    "write",
    "log",
)


@numba.njit("void(f8[:], f8[:], f8[:], f8)", cache=True)
def _integrate(q: np.ndarray, qdot: np.ndarray, qddot: np.ndarray, dt: float) -> None:
    """q̇ += q̈ dt, then q += q̇ dt (semi-implicit Euler), in place; compiled: four numpy calls otherwise."""
    for j in range(q.shape[0]):
        qdot[j] += qddot[j] * dt
        q[j] += qdot[j] * dt


@numba.njit(
    "void(f8[:], int64[:], f8, f8, f8, f8[:], f8[:], f8[:], f8[:], f8[:], f8[:], "
    f"UniTuple(int64, {len(STAGES)}), int64, b1, {LOG_TYPES})",
    cache=True,
)
def _fill_row(
    row: np.ndarray,
    at: np.ndarray,
    time: float,
    iteration: float,
    seq: float,
    q: np.ndarray,
    q_d: np.ndarray,
    qdot_d: np.ndarray,
    qddot_d: np.ndarray,
    tau_d: np.ndarray,
    solver: np.ndarray,
    ticks: tuple[int, ...],
    log_ns: int,
    failed: bool,
    errors: np.ndarray,
    error_slices: np.ndarray,
    bounds: np.ndarray,
    bounded: np.ndarray,
    C: np.ndarray,
    row_lower: np.ndarray,
    row_upper: np.ndarray,
    row_start: np.ndarray,
    rows_used: np.ndarray,
) -> None:
    """The controller's part of a log row, in one compiled call: t, iteration, seq and the five joint
    vectors from the start; from ``at[0]`` the tasks' ‖e‖ and the constraints' active counts
    (:func:`_log_scalars` on TaskQP.log_arrays, zero counts on a held step); the four ``solver`` values
    at ``at[1]``; at ``at[2]`` the µs of each stage from the clock readings at each stage's start and
    at write's end (ns), the log stage's being the last one measured (the previous step's)."""
    row[0], row[1], row[2] = time, iteration, seq
    n = q.shape[0]
    for j in range(n):
        row[3 + j] = q[j]
        row[3 + n + j] = q_d[j]
        row[3 + 2 * n + j] = qdot_d[j]
        row[3 + 3 * n + j] = qddot_d[j]
        row[3 + 4 * n + j] = tau_d[j]
    scalars = row[at[0] : at[1]]
    _log_scalars(
        qddot_d,
        errors,
        error_slices,
        bounds,
        bounded,
        C,
        row_lower,
        row_upper,
        row_start,
        rows_used,
        ACTIVE,
        scalars,
    )
    if failed:  # no constraint is active on a held command
        scalars[error_slices.shape[0] :] = 0.0
    for i in range(solver.shape[0]):
        row[at[1] + i] = solver[i]
    for i in range(len(ticks) - 1):
        row[at[2] + i] = (ticks[i + 1] - ticks[i]) * 1e-3
    row[at[2] + len(ticks) - 1] = log_ns * 1e-3


def _build(
    kind: str,
    data: dict[str, Any],
    file: str | None,
    loc: tuple[str | int, ...],
    factory: Callable[[type, Any], Any],
) -> Any:
    cls, cfg = validate_entry(kind, data, file=file, loc=loc)
    try:
        return factory(cls, cfg)
    except ConfigError as exc:
        raise exc.located(file=file, prefix=loc) from None


def _add_unique(named: dict[str, Any], item: Any, file: str | None, loc: tuple[str | int, ...]) -> None:
    if item.name in named:
        raise ConfigError(
            f"duplicate name {item.name!r}; give each a distinct 'name'", file=file, loc=(*loc, "name")
        )
    named[item.name] = item


@dataclass
class RunStats:
    """What a run went through, for its summary: failures, held steps, relaxed rows."""

    steps: int = 0
    held: int = 0  # steps whose command was held (the solver failed)
    longest_hold: int = 0  # most held steps in a row
    first_failure: str | None = None  # "t = … s: <reason>"
    relaxed_steps: int = 0  # steps with rows relaxed (the rows are summed by TaskQP.relaxed_total)
    _hold_run: int = field(default=0, repr=False)

    def count(self, ctrl: Controller) -> None:
        self.steps += 1
        if ctrl.solver_failed:
            self.held += 1
            self._hold_run += 1
            self.longest_hold = max(self.longest_hold, self._hold_run)
            if self.first_failure is None:
                self.first_failure = f"t = {ctrl.time:.3f} s: {ctrl.last_error}"
        else:
            self._hold_run = 0
        self.relaxed_steps += ctrl.qp.relaxed_rows > 0

    @property
    def failed_share(self) -> float:
        return self.held / self.steps if self.steps else 0.0

    def summary(self, relaxed_rows: int) -> str:
        """One line: held steps (share, longest run, first reason) and ``relaxed_rows`` (the run's)."""
        if self.held:
            failures = (
                f"solver failed on {self.held} of {self.steps} steps ({100 * self.failed_share:.1f} %, "
                f"longest {self.longest_hold} in a row; first at {self.first_failure}), command held"
            )
        else:
            failures = f"solver failures: 0 of {self.steps} steps"
        return f"{failures}; relaxed rows: {relaxed_rows} in {self.relaxed_steps} steps"


class Controller:
    """Owns the robot state, the tasks, constraints, solver, plugins, interface and log."""

    def __init__(
        self,
        config: ControllerConfig,
        *,
        file: str | None = None,
        robot: RobotModel | None = None,
        log_path: str | None = None,
    ) -> None:
        require_finite(config, file=file)  # a config built in Python has not been through validate()
        self.config = config
        self.file = file
        try:
            self.robot = robot or load_robot(robot_reference(config, file))
        except ConfigError as exc:
            raise exc if exc.file else exc.located(file=file, prefix=("robot",)) from None
        self.dt = config.timestep
        nv = self.robot.nv
        self.state = RobotState(self.robot)
        self._dynamics_data = self.robot.model.createData()  # RNEA must not move the state's frames
        self.q_d = self.robot.default_q.copy()
        self.qdot_d = np.zeros(nv)
        self.qddot_d = np.zeros(nv)
        self.tau_d = np.zeros(nv)
        self.q_measured = self.q_d.copy()
        self.sensors: Sensors | None = None
        self.time = 0.0  # s since start, controller clock
        self.iteration = 0
        self.solver_failures = 0
        self.solver_failed = False  # this iteration held the command
        self.last_error: SolverError | None = None
        self.datastore = DataStore()
        self._ticks = (0,) * len(STAGES)  # ns, perf_counter_ns at each stage's start and at write's end
        self._log_ns = 0  # ns, the last log stage
        self.stats = RunStats()  # since start()

        self.tasks: dict[str, Task] = {}
        for i, data in enumerate(config.tasks):
            task = _build("tasks", data, file, ("tasks", i), lambda cls, cfg: cls(cfg, self.robot))
            _add_unique(self.tasks, task, file, ("tasks", i))
        self.constraints: dict[str, Constraint] = {}
        for i, data in enumerate(config.constraints):
            c = _build(
                "constraints", data, file, ("constraints", i), lambda cls, cfg: cls(cfg, self.robot, self.dt)
            )
            _add_unique(self.constraints, c, file, ("constraints", i))
        self.qp = self._make_qp()
        plugins: dict[str, Plugin] = {}
        for i, data in enumerate(config.plugins):
            plugin = _build("plugins", data, file, ("plugins", i), lambda cls, cfg: cls(cfg, self))
            _add_unique(plugins, plugin, file, ("plugins", i))
        self.plugins: list[Plugin] = list(plugins.values())  # run in YAML order
        self.interface: RobotInterface = _build(
            "interfaces",
            config.interface,
            file,
            ("interface",),
            lambda cls, cfg: cls(cfg, self.robot.joint_names, self.dt, self.robot),
        )
        self.log_path = log_path if log_path is not None else config.log.path
        self.log: ParquetLog | None = None
        self._started = False

    @classmethod
    def from_yaml(cls, path: str | Path, *, log_path: str | None = None) -> Controller:
        config, file = load_controller_config(path)
        return cls(config, file=file, log_path=log_path)

    def _make_qp(self) -> TaskQP:
        try:
            return TaskQP(
                list(self.tasks.values()), list(self.constraints.values()), self.robot.nv, self.config.solver
            )
        except ConfigError as exc:
            raise exc.located(file=self.file) from None

    # -- lifecycle -----------------------------------------------------------------------------
    def start(self) -> None:
        """Connect, take the measured posture as q_d (q̇_d = 0); reset the clock, the counters, the
        solver (cold), tasks, constraints and plugins; open the log. A started controller is stopped
        first, so start → stop → start runs the same steps again. If any of it fails, what was opened
        is released before the error propagates."""
        if self._started:
            self.stop()
        self.time, self.iteration = 0.0, 0
        self.solver_failures, self.solver_failed, self.last_error = 0, False, None
        self.stats = RunStats()
        self.qddot_d[:] = 0.0
        self.tau_d[:] = 0.0
        self._ticks, self._log_ns = (0,) * len(STAGES), 0
        self.qp = self._make_qp()  # no warm start, no state carried over from the last run
        self._started = True  # from here on, stop() has something to release
        try:
            self.sensors = self.interface.start(self.robot.default_q)
            self._restart_from_measured()
            if self.log_path:
                self.log = self._open_log(self.log_path)
        except BaseException:
            self.stop()
            raise

    def _open_log(self, path: str) -> ParquetLog:
        try:
            return ParquetLog(
                path,
                self._log_columns(),
                self.config.log.flush_every,
                metadata={
                    "joints": ",".join(self.robot.joint_names),
                    "timestep": str(self.dt),
                    "robot": self.robot.module.name,
                },
            )
        except OSError as exc:  # e.g. a folder where the file should be, no permission
            raise ConfigError(f"cannot write the log: {exc}", file=self.file, loc=("log", "path")) from None

    def _restart_from_measured(self) -> None:
        """q_d = the measured posture (in limits), q̇_d = 0, and everything reset from there."""
        assert self.sensors is not None
        self.q_measured = self.sensors.q.copy()
        self.q_d[:] = np.clip(self.q_measured, self.robot.limits.lower, self.robot.limits.upper)
        self.qdot_d[:] = 0.0
        self.state.update(self.q_d, self.qdot_d)
        for task in self.tasks.values():
            task.reset(self.state)
        for c in self.constraints.values():
            c.reset(self.state)
        for plugin in self.plugins:
            plugin.reset(self)

    def stop(self) -> None:
        """Close the log and the interface (the interface even if closing the log fails); safe to
        call twice."""
        log, self.log = self.log, None
        try:
            if log is not None:
                log.close()
        finally:
            if self._started:
                self._started = False
                self.interface.stop()

    def run(
        self,
        duration: float | None = None,
        *,
        should_stop: Callable[[], bool] | None = None,
        on_step: Callable[[int], None] | None = None,
    ) -> int:
        """Start, step for ``duration`` s (config's if None; forever if both None), stop; ``on_step``
        is called with the number of steps done after each. Returns the number of steps."""
        duration = duration if duration is not None else self.config.duration
        steps = None if duration is None else round(duration / self.dt)
        if should_stop is not None:
            self.interface.stop_requested = should_stop
        done = 0
        try:
            self.start()
            while steps is None or done < steps:
                if should_stop is not None and should_stop():
                    break
                self.step()
                done += 1
                if on_step is not None:
                    on_step(done)
        finally:
            self.stop()
        return done

    # -- one iteration -------------------------------------------------------------------------
    def step(self) -> None:
        """One control iteration; see the module docstring."""
        clock = time.perf_counter_ns
        t0 = clock()
        if self.iteration > 0:  # the first iteration answers the sensors start() returned
            self.sensors = self.interface.read()
            if self.sensors.extra.get("resumed"):  # a robot process came back: start again from it
                self._restart_from_measured()
        if self.sensors is None:
            raise TaskqpError("Controller.step() before start()")
        self.q_measured = self.sensors.q
        t1 = clock()
        for plugin in self.plugins:
            plugin.before(self)
        t2 = clock()
        if self.config.integration == "closed_loop":
            self.q_d[:] = self.q_measured
        self.state.update(self.q_d, self.qdot_d)
        t3 = clock()
        self.solver_failed = False
        try:
            problem = self.qp.build(self.state)
            t4 = clock()
            qddot = self.qp.solve_built(problem)
        except SolverError as exc:
            t4 = clock()
            self._hold(exc)
        else:
            self.qddot_d[:] = qddot
        t5 = clock()
        _integrate(self.q_d, self.qdot_d, self.qddot_d, self.dt)
        t6 = clock()
        # τ_d realises q̈_d at the state the QP chose it at, (q, q̇) before integration: the state
        # the torque rows were built at. A held step asks for no motion: gravity at the held q_d.
        v = self.qdot_d if self.solver_failed else self.state.v
        self.tau_d[:] = pin.rnea(self.robot.model, self._dynamics_data, self.state.q, v, self.qddot_d)
        t7 = clock()
        for plugin in self.plugins:
            plugin.after(self)
        t8 = clock()
        self.interface.write(
            Command(self.q_d.copy(), self.qdot_d.copy(), self.tau_d.copy(), self.sensors.seq)
        )
        t9 = clock()
        self._ticks = (t0, t1, t2, t3, t4, t5, t6, t7, t8, t9)  # the stages' µs derived when asked
        if self.log is not None:
            self._log_row()
        self._log_ns = clock() - t9
        self.stats.count(self)
        self.iteration += 1
        self.time += self.dt

    @property
    def timings(self) -> dict[str, float]:
        """µs per stage (STAGES) of the last iteration; the step keeps only its clock readings."""
        t = self._ticks
        times = {name: (t[i + 1] - t[i]) * 1e-3 for i, name in enumerate(STAGES[:-1])}
        times["log"] = self._log_ns * 1e-3
        return times

    def _hold(self, error: SolverError) -> None:
        self.solver_failed = True
        self.solver_failures += 1
        self.last_error = error
        if self.solver_failures == 1:
            _log.warning(
                "solver failed at t = %.3f s (iteration %d): %s; holding the command (q̇_d = 0); "
                "the run's summary counts the failures",
                self.time,
                self.iteration,
                error,
            )
        self.qddot_d[:] = 0.0
        self.qdot_d[:] = 0.0
        for plugin in self.plugins:
            plugin.on_solver_failure(self, error)

    # -- log -----------------------------------------------------------------------------------
    def _log_columns(self) -> list[str]:
        joints = self.robot.joint_names
        cols = ["t", "iteration", "seq"]
        for prefix in ("q", "q_d", "qdot_d", "qddot_d", "tau_d"):
            cols += [f"{prefix}.{j}" for j in joints]
        cols += [f"error.{name}" for name in self.tasks]
        cols += [f"active.{name}" for name in self.constraints]
        cols += ["solver.ok", "solver.iterations", "solver.failures", "solver.relaxed_rows"]
        cols += [f"time.{s}" for s in STAGES]
        # Plugins' and the interface's own scalars, under "<plugin name>." and "interface.", each
        # source's into its span of the row: by its log_into, or picked from its dict in column order
        # by one itemgetter (a scalar for one key).
        self._log_sources: list[tuple[Callable[[], Any] | None, Any, int, int]] = []
        sources: list[Plugin | RobotInterface] = [*self.plugins, self.interface]
        for source in sources:
            keys = list(source.log_values())
            if keys:
                prefix = source.name if isinstance(source, Plugin) else "interface"
                into = source.log_into if isinstance(source, Plugin) else None
                self._log_sources.append(
                    (None, into, len(cols), len(cols) + len(keys))
                    if into is not None
                    else (source.log_values, itemgetter(*keys), len(cols), len(cols) + len(keys))
                )
                cols += [f"{prefix}.{k}" for k in keys]
        # Spans of the row: the vectors, the tasks' and constraints' scalars, the solver's, the times.
        nv = self.robot.nv
        vectors = 3 + 5 * nv
        scalars = vectors + len(self.tasks) + len(self.constraints)
        # Where the tasks' and constraints' scalars, the solver's values and the times start.
        self._log_at = np.array([vectors, scalars, scalars + 4], dtype=np.int64)
        self._log_qp = self.qp.log_arrays()
        self._log_solver = np.zeros(4)  # ok, iterations, failures, relaxed rows
        return cols

    def _log_row(self) -> None:
        assert self.log is not None and self.sensors is not None
        row = self.log.row()
        failed = self.solver_failed
        last = self.qp.last
        solver = self._log_solver
        solver[0] = 0.0 if failed else 1.0
        solver[1] = last.iterations if last is not None else 0
        solver[2] = self.solver_failures
        solver[3] = self.qp.relaxed_rows
        _fill_row(
            row,
            self._log_at,
            self.time,
            self.iteration,
            self.sensors.seq,
            self.q_measured,
            self.q_d,
            self.qdot_d,
            self.qddot_d,
            self.tau_d,
            solver,
            self._ticks,
            self._log_ns,
            failed,
            *self._log_qp,
        )
        for values, pick, start, stop in self._log_sources:
            if values is None:
                pick(row[start:stop])
            else:
                row[start:stop] = pick(values())
