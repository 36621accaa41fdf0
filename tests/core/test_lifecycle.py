"""Controller lifecycle: start resets everything a run changed; whatever start opened is released."""

from __future__ import annotations

import signal
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from taskqp.config import ControllerConfig
from taskqp.controller import Controller
from taskqp.errors import ConfigError, InterfaceError
from tests.sim import conftest as sim

spawn_robot = sim.spawn_robot  # real robot processes on free loopback ports

MOTION: dict[str, Any] = {
    "robot": "pepper",
    "tasks": [{"type": "posture", "stiffness": 10.0}],
    "constraints": [{"type": "joint_limits"}, {"type": "self_collision"}],
    "plugins": [
        {
            "type": "posture_sequence",
            "waypoints": [
                {"at": 0.0, "target": {"LShoulderPitch": 0.0, "LShoulderRoll": 0.3, "LElbowRoll": -0.5}},
                {"at": 0.3, "target": {"LShoulderPitch": -0.6, "LShoulderRoll": 0.6, "LElbowRoll": -1.0}},
            ],
        }
    ],
}


def trajectory(ctrl: Controller, seconds: float) -> np.ndarray:
    rows: list[np.ndarray] = []
    ctrl.run(seconds, on_step=lambda _: rows.append(np.concatenate([ctrl.q_d, ctrl.tau_d, [ctrl.time]])))
    return np.array(rows)


def test_start_stop_start_runs_the_same_steps(tmp_path: Path) -> None:
    """The posture sequence is timed by ctrl.time: a restart that kept the clock would skip waypoints."""
    ctrl = Controller(ControllerConfig.model_validate(MOTION), log_path=str(tmp_path / "log.parquet"))
    first = trajectory(ctrl, 0.6)
    assert ctrl.iteration == 50 and ctrl.stats.steps == 50
    second = trajectory(ctrl, 0.6)
    np.testing.assert_array_equal(second, first)
    assert ctrl.iteration == 50 and ctrl.time == pytest.approx(0.6)
    ctrl.start()  # start while started: stops first, then starts over
    ctrl.step()
    ctrl.start()
    assert ctrl.iteration == 0 and ctrl.time == 0.0
    ctrl.step()
    ctrl.stop()
    np.testing.assert_array_equal(ctrl.q_d, first[0, : ctrl.robot.nv])


def test_start_resets_the_failure_counters_and_the_solver() -> None:
    """A run whose solver fails (12 iterations, tolerance 1e-14) leaves counters; the next start clears them
    and the solver starts cold: a fresh controller on the same config fails on the same steps."""
    failing = {**MOTION, "solver": {"max_iterations": 12, "eps_abs": 1e-14}}
    ctrl = Controller(ControllerConfig.model_validate(failing))

    def failures(c: Controller) -> list[bool]:
        flags: list[bool] = []
        c.run(0.36, on_step=lambda _: flags.append(c.solver_failed))
        assert c.solver_failures == sum(flags) == c.stats.held > 0
        return flags

    first, second = failures(ctrl), failures(ctrl)
    assert first == second == failures(Controller(ControllerConfig.model_validate(failing)))


def robot_says(proc: sim.RobotProc, text: str, times: int) -> bool:
    """Whether the robot process has printed ``text`` (e.g. "controller left") ``times`` times within 30 s."""
    deadline = time.monotonic() + 30.0
    while proc.output().count(text) < times and time.monotonic() < deadline:
        time.sleep(0.05)
    return proc.output().count(text) == times


def zenoh_controller(proc: sim.RobotProc, **extra: Any) -> Controller:
    # connect_timeout: a robot process starting on a loaded machine takes more than the 10 s default
    interface = {"type": "zenoh", "endpoint": proc.endpoint, "timeout": 0.5, "connect_timeout": 120}
    return Controller(ControllerConfig.model_validate({**MOTION, "interface": interface, **extra}))


def test_a_start_that_fails_after_connecting_releases_the_interface(spawn_robot: Any, tmp_path: Path) -> None:
    """The log cannot be opened (its folder is a file) after the interface has connected."""
    proc = spawn_robot()
    (tmp_path / "taken").write_text("a file, not a folder")
    ctrl = zenoh_controller(proc, log={"path": str(tmp_path / "taken" / "log.parquet")})
    with pytest.raises(ConfigError, match=r"log\.path: cannot write the log: "):
        ctrl.run(0.1)
    assert robot_says(proc, "controller left", 1), proc.output()  # its session and token are gone
    ctrl.log_path = None
    assert ctrl.run(0.06) == 5  # and the robot takes the next controller


def test_a_restarted_zenoh_interface_still_notices_silence(spawn_robot: Any) -> None:
    proc = spawn_robot()
    ctrl = zenoh_controller(proc)
    assert ctrl.run(0.06) == 5
    ctrl.start()
    assert robot_says(proc, "controller connected", 2), proc.output()
    proc.popen.send_signal(signal.SIGSTOP)  # frozen: no state, but the link and its token stay up
    raised: list[BaseException] = []

    def steps() -> None:
        try:
            for _ in range(100):
                ctrl.step()
        except InterfaceError as exc:
            raised.append(exc)

    worker = threading.Thread(target=steps, daemon=True)
    try:
        worker.start()
        worker.join(10.0)  # the timeout is 0.5 s; without the wake-up thread recv() blocks for ever
    finally:
        proc.popen.send_signal(signal.SIGCONT)
    worker.join(10.0)
    ctrl.stop()
    assert raised and "stopped publishing" in str(raised[0]), raised
