"""The ``taskqp`` command. Errors print one line on stderr and exit 2, never a traceback."""

from __future__ import annotations

import argparse
import json
import signal
import sys
from collections.abc import Sequence
from types import FrameType

from taskqp.errors import TaskqpError
from taskqp.sim.cli import add_commands as add_sim_commands

EXIT_USAGE = 2


def _cmd_run(args: argparse.Namespace) -> int:
    from taskqp.controller import Controller

    controller = Controller.from_yaml(args.config, log_path=args.log)
    stop = {"requested": False}

    def on_signal(signum: int, frame: FrameType | None) -> None:
        stop["requested"] = True

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    steps = controller.run(args.duration, should_stop=lambda: stop["requested"])
    errors = ", ".join(f"{n}={t.error_norm():.4g}" for n, t in controller.tasks.items())
    print(
        f"ran {steps} steps ({steps * controller.dt:.3f} s) on {controller.robot.module.name}; "
        f"task errors: {errors or 'none'}; solver failures: {controller.solver_failures}"
        + (f"; log: {controller.log.path}" if controller.log is not None else "")
    )
    return 0


def _cmd_robots(args: argparse.Namespace) -> int:
    from taskqp.registry import registry
    from taskqp.robot.model import load_robot

    for entry in registry("robots").entries():
        try:
            robot = load_robot(entry.name)
            detail = f"{robot.nv} joints, frames: {', '.join(robot.module.frames) or '-'}"
        except TaskqpError as exc:
            detail = f"unavailable: {exc}"
        print(f"{entry.name:12s} ({entry.provider}) {detail}")
    return 0


def _cmd_plugins(args: argparse.Namespace) -> int:
    from taskqp.registry import GROUPS, registry

    for kind in GROUPS:
        if kind == "robots":
            continue
        print(f"{kind}:")
        for entry in registry(kind).entries():
            print(f"  {entry.name:18s} {entry.target}  [{entry.provider}]")
    return 0


def _cmd_config(args: argparse.Namespace) -> int:
    import yaml

    from taskqp.config import load_controller_config, resolved_config

    config, file = load_controller_config(args.config)
    print(yaml.safe_dump(resolved_config(config, file), sort_keys=False), end="")
    return 0


def _cmd_demo(args: argparse.Namespace) -> int:
    from pathlib import Path

    from taskqp.demo import run_demo

    return run_demo(Path(args.out), seed=args.seed, record=args.record)


def _cmd_schema(args: argparse.Namespace) -> int:
    from taskqp.config import controller_schema

    print(json.dumps(controller_schema(), indent=2))
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="taskqp", description="task-space QP control framework")
    sub = parser.add_subparsers(dest="command", required=True)
    run = sub.add_parser("run", help="run a controller YAML")
    run.add_argument("config")
    run.add_argument("--duration", type=float, help="s; overrides the YAML's duration")
    run.add_argument("--log", help="Parquet log file; overrides the YAML's log.path")
    run.set_defaults(func=_cmd_run)
    sub.add_parser("robots", help="list registered robot modules").set_defaults(func=_cmd_robots)
    sub.add_parser("plugins", help="list registered tasks, constraints, plugins, interfaces").set_defaults(
        func=_cmd_plugins
    )
    sub.add_parser("schema", help="print the JSON Schema of the controller YAML").set_defaults(
        func=_cmd_schema
    )
    config = sub.add_parser("config", help="print a controller YAML with every default filled in")
    config.add_argument("config")
    config.set_defaults(func=_cmd_config)
    demo = sub.add_parser(
        "demo", help="simulated Pepper over Zenoh: a scripted motion, one touch, log and plot"
    )
    demo.add_argument("--out", default="out/demo", help="folder for the log and the plot (default out/demo)")
    demo.add_argument("--seed", type=int, default=0, help="the robot's encoder noise seed")
    demo.add_argument("--record", metavar="FILE.mp4", help="also record a video of the robot")
    demo.set_defaults(func=_cmd_demo)
    add_sim_commands(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args))
    except TaskqpError as exc:
        print(f"taskqp: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print("taskqp: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
