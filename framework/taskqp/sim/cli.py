"""``taskqp sim`` (run the simulated robot process) and ``taskqp touch`` (push one of its links)."""

from __future__ import annotations

import argparse
import importlib.resources
import os
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

import taskqp
from taskqp import protocol as p
from taskqp.errors import ConfigError, InterfaceError, TaskqpError


def etc_dir() -> Path:
    """The configs shipped with taskqp (controllers, sim, scenarios, Zenoh): package data, so an
    installed wheel has them too; in a checkout, ``etc/`` at the root links here."""
    return Path(str(importlib.resources.files(taskqp) / "etc"))


def default_sim_config(robot: str) -> Path:
    path = etc_dir() / "sim" / f"{robot}.yaml"
    if not path.is_file():
        raise ConfigError(
            f"no simulator config for robot {robot!r}: {path} does not exist; pass --config FILE"
        )
    return path


def add_sim_command(subparsers: Any) -> None:
    """``taskqp sim``: registered under ``taskqp.commands`` like any third-party command."""
    sim = subparsers.add_parser(
        "sim",
        help="run the simulated robot process (MuJoCo) on Zenoh",
        description="Serve a simulated robot on taskqp/<robot>/ (docs/protocol.md).",
    )
    sim.add_argument("robot", help="robot module name (e.g. pepper) or module YAML path")
    sim.add_argument("--config", help="simulator YAML (default: etc/sim/<robot>.yaml)")
    clock = sim.add_mutually_exclusive_group()
    clock.add_argument(
        "--lockstep",
        dest="clock",
        action="store_const",
        const="lockstep",
        help="advance one cycle per controller command: deterministic (default)",
    )
    clock.add_argument(
        "--realtime",
        dest="clock",
        action="store_const",
        const="realtime",
        help="wall-clock cycle of control_dt; latest command wins; watchdog hold",
    )
    sim.set_defaults(clock="lockstep", func=_cmd_sim)
    sim.add_argument("--scenario", help="scripted touches (YAML, see etc/scenarios/)")
    sim.add_argument("--zenoh-config", help="Zenoh JSON5 file (default: loopback, etc/zenoh/robot.json5)")
    sim.add_argument("--port", type=int, help="listen on this port instead of the config's")
    sim.add_argument(
        "--record",
        metavar="FILE.mp4",
        help="record a video, a frame every 4 cycles (~50 ms each: slows lockstep, overruns "
        "realtime); renders through EGL unless MUJOCO_GL says otherwise",
    )
    sim.add_argument("--name", help="key prefix taskqp/<name>/ (default: the robot module's name)")
    sim.add_argument("--seed", type=int, default=0, help="encoder noise seed (default 0)")
    sim.add_argument("--duration", type=float, help="s of robot time, then exit")
    sim.add_argument("--max-cycles", type=int, help="control cycles, then exit")


def add_touch_command(subparsers: Any) -> None:
    """``taskqp touch``: registered under ``taskqp.commands``."""
    touch = subparsers.add_parser(
        "touch",
        help="push a link of a running robot process",
        description="Apply a force to a link of a running `taskqp sim`.",
    )
    touch.add_argument("link")
    touch.add_argument(
        "--force", type=float, nargs=3, required=True, metavar=("FX", "FY", "FZ"), help="N, world frame"
    )
    touch.add_argument(
        "--point",
        type=float,
        nargs=3,
        default=[0.0, 0.0, 0.0],
        metavar=("X", "Y", "Z"),
        help="m, in the link frame (default: the link origin)",
    )
    touch.add_argument("--duration", type=float, required=True, help="s")
    touch.add_argument("--ramp", type=float, default=0.02, help="s of ramp in and out (default 0.02)")
    touch.add_argument("--robot", default="pepper", help="key prefix taskqp/<robot>/ (default pepper)")
    touch.add_argument("--zenoh-config", help="Zenoh JSON5 file (default: loopback)")
    touch.add_argument("--port", type=int, help="the robot process's port")
    touch.add_argument(
        "--timeout", type=float, default=3.0, help="s to wait for the robot to answer and take it (default 3)"
    )
    touch.set_defaults(func=_cmd_touch)


# Renders one frame offscreen: run in a child, because a GL backend that cannot load breaks MuJoCo's
# import for the whole process, physics included.
_RENDER_PROBE = "import mujoco; mujoco.Renderer(mujoco.MjModel.from_xml_string('<mujoco/>'), 8, 8).render()"


def _rendering_problem() -> str | None:
    """Why offscreen rendering fails here (None if it works), with MUJOCO_GL defaulting to EGL."""
    os.environ.setdefault("MUJOCO_GL", "egl")  # headless; MuJoCo reads it once, at import
    probe = subprocess.run([sys.executable, "-c", _RENDER_PROBE], capture_output=True, text=True, timeout=60)
    if probe.returncode == 0:
        return None
    lines = probe.stderr.strip().splitlines() or ["the renderer exited with code " + str(probe.returncode)]
    return f"video: cannot render offscreen with MUJOCO_GL={os.environ['MUJOCO_GL']}: {lines[-1]}"


def _cmd_sim(args: argparse.Namespace) -> int:
    if args.record and (problem := _rendering_problem()) is not None:
        print(f"taskqp sim: not recording: {problem}", file=sys.stderr, flush=True)
        del os.environ["MUJOCO_GL"]  # physics needs no GL: import MuJoCo without the broken backend
        args.record = None
    from taskqp.robot.model import RobotModel
    from taskqp.robot.module import load_robot_module
    from taskqp.sim.config import SimConfig
    from taskqp.sim.process import ProcessOptions, RobotProcess, install_signal_handlers
    from taskqp.sim.robot import SimRobot
    from taskqp.sim.scenario import Scenario
    from taskqp.zenoh_config import open_session

    for name in ("duration", "max_cycles"):
        value = getattr(args, name)
        if value is not None and value <= 0:
            raise ConfigError(f"--{name.replace('_', '-')} must be positive, got {value}")
    module = load_robot_module(args.robot)
    config = SimConfig.load(args.config or default_sim_config(module.name))
    scenario = Scenario.load(args.scenario) if args.scenario else None
    robot = SimRobot(module, config, seed=args.seed, scenario=scenario)
    options = ProcessOptions(clock=args.clock, max_cycles=args.max_cycles, duration=args.duration)
    recorder = _recorder(robot, args.record) if args.record else None
    session = open_session("robot", args.zenoh_config, port=args.port)
    try:
        initial = robot.sim_model.default_q
        velocity = RobotModel(module).limits.velocity  # MuJoCo has no velocity limit: the URDF's
        process = RobotProcess(
            robot, args.name or module.name, session, options, recorder, initial_q=initial, velocity=velocity
        )
        install_signal_handlers(process)
        process.run()
    finally:
        session.close()
    return 0


def _recorder(robot: Any, path: str) -> Any:
    from taskqp.sim.video import Recorder

    every = 4
    try:
        return Recorder(robot.mj_model, robot.mj_data, path, every=every, fps=1 / (every * robot.control_dt))
    except TaskqpError as exc:  # e.g. no OpenGL here: the run is still worth doing
        print(f"taskqp sim: not recording: {exc}", file=sys.stderr, flush=True)
        return None


def _cmd_touch(args: argparse.Namespace) -> int:
    import zenoh

    from taskqp.interfaces.zenoh import query_info
    from taskqp.zenoh_config import open_session

    if not args.duration > 0 or args.ramp < 0:
        raise ConfigError(
            f"--duration must be positive and --ramp not negative (got {args.duration}, {args.ramp})"
        )
    keys = p.Keys(args.robot)
    msg = p.TouchMsg(args.link, np.array(args.point), np.array(args.force), args.duration, args.ramp)
    p.encode_touch(msg)  # the message's own checks, before connecting
    session = open_session("controller", args.zenoh_config, port=args.port)
    try:
        states = session.declare_subscriber(keys.state, zenoh.handlers.RingChannel(1))
        info = query_info(session, keys, args.timeout)
        if info is None:
            raise InterfaceError(f"no robot process answered on {keys.info} within {args.timeout} s")
        if args.link not in info.links:
            raise ConfigError(
                f"unknown link {args.link!r} (robot {info.robot!r} has: {', '.join(info.links)})"
            )
        layout = p.JointLayout(info.joints)
        deadline = time.monotonic() + args.timeout

        def newest(after: int) -> p.StateMsg:
            while True:
                sample = states.try_recv()
                if sample is not None:
                    state = p.decode_state(layout, sample.payload.to_bytes())
                    if state.seq > after or state.lockstep:  # a lockstep robot may wait: it republishes
                        return state
                if time.monotonic() > deadline:
                    raise InterfaceError(f"no state on {keys.state} within {args.timeout} s")
                time.sleep(0.005)

        publisher = session.declare_publisher(
            keys.touch, express=True, congestion_control=zenoh.CongestionControl.BLOCK
        )
        # A touch answers a state the robot published (docs/protocol.md): the newest, then the robot's
        # counters say whether it took it (which also means the sample has left before we close).
        state = newest(-1)
        before = state.counters
        publisher.put(p.encode_touch(msg, state.seq, state.stamp))
        while True:
            state = newest(state.seq)
            c = state.counters
            if c.touches > before.touches:
                break
            if c.touches_refused > before.touches_refused:
                raise InterfaceError(
                    f"the robot process on {keys.prefix} refused the touch (its log says why; a touch "
                    f"must answer one of its newest {p.TOUCH_WINDOW} states)"
                )
    finally:
        session.close()
    print(
        f"touch taken by {keys.prefix} at cycle {state.seq}: {args.link} {args.force} N at {args.point} m "
        f"for {args.duration} s"
    )
    return 0
