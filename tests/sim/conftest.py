"""Helpers for the end-to-end tests: real robot processes on free loopback ports, always reaped."""

from __future__ import annotations

import contextlib
import signal
import subprocess
import sys
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from taskqp.interfaces.base import Sensors
from taskqp.interfaces.zenoh import ZenohInterface
from taskqp.robot.model import load_robot
from taskqp.zenoh_config import free_loopback_port

DT = 0.012


def sim_joint_names() -> list[str]:
    """Pepper's controlled joints in the controller's (pinocchio's) order, which the robot process uses."""
    return load_robot("pepper").joint_names


@dataclass
class RobotProc:
    popen: subprocess.Popen[bytes]
    port: int
    log: Path

    @property
    def endpoint(self) -> str:
        return f"tcp/127.0.0.1:{self.port}"

    def output(self) -> str:
        return self.log.read_text(errors="replace")

    def stop(self, sig: int = signal.SIGTERM, timeout: float = 10.0) -> int:
        if self.popen.poll() is None:
            self.popen.send_signal(sig)
        return self.popen.wait(timeout)


@pytest.fixture
def spawn_robot(tmp_path: Path) -> Iterator[Callable[..., RobotProc]]:
    """``spawn_robot(*sim_args, port=None, cwd=None)`` starts ``python -m taskqp.sim.process pepper
    --port N *sim_args`` (on a free port unless given one)."""
    procs: list[RobotProc] = []

    def spawn(*args: str, port: int | None = None, cwd: Path | None = None) -> RobotProc:
        port = port or free_loopback_port()
        log = tmp_path / f"robot-{port}-{len(procs)}.log"
        with log.open("wb") as out:
            popen = subprocess.Popen(
                [sys.executable, "-m", "taskqp.sim.process", "pepper", "--port", str(port), *args],
                stdout=out,
                stderr=subprocess.STDOUT,
                cwd=cwd,
            )
        proc = RobotProc(popen, port, log)
        procs.append(proc)
        return proc

    yield spawn
    for proc in procs:
        if proc.popen.poll() is None:
            proc.popen.terminate()
            try:
                proc.popen.wait(5)
            except subprocess.TimeoutExpired:
                proc.popen.kill()
                proc.popen.wait(5)


@pytest.fixture
def connect() -> Iterator[Callable[..., tuple[ZenohInterface, Sensors]]]:
    """``connect(proc, **config)`` starts a ZenohInterface on the process; stopped at teardown."""
    interfaces: list[ZenohInterface] = []

    def make(
        proc: RobotProc, joint_names: list[str] | None = None, timestep: float = DT, **config: Any
    ) -> tuple[ZenohInterface, Sensors]:
        # A robot process starting on a loaded machine (load 16 on 2 cores) took more than 10 s.
        cfg = ZenohInterface.Config.model_validate(
            {"type": "zenoh", "robot": "pepper", "endpoint": proc.endpoint, "connect_timeout": 60.0, **config}
        )
        interface = ZenohInterface(cfg, joint_names or sim_joint_names(), timestep, None)
        interfaces.append(interface)
        return interface, interface.start(np.zeros(len(interface.joint_names)))

    yield make
    for interface in interfaces:
        with contextlib.suppress(Exception):
            interface.stop()
