"""The ``taskqp`` command. Errors print one line on stderr and exit 2, never a traceback."""

from __future__ import annotations

import argparse
import json
import logging
import sys
import warnings
from collections.abc import Sequence
from typing import Any

from taskqp.errors import TaskqpError
from taskqp.stopping import stop_on_signals

EXIT_FAILED_RUN = 1  # the run went through but the solver failed on too many steps
EXIT_USAGE = 2
PROGRESS_DELAY = 3.0  # s of wall time before `taskqp run` shows a progress bar


def _cmd_run(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from taskqp.controller import Controller

    controller = Controller.from_yaml(args.config, log_path=args.log)
    duration = args.duration if args.duration is not None else controller.config.duration
    total = None if duration is None else round(duration / controller.dt)
    # Shown on a terminal once a run has taken PROGRESS_DELAY s; robot time, in steps.
    with (
        stop_on_signals() as stop_requested,
        tqdm(total=total, unit="step", delay=PROGRESS_DELAY, leave=False, disable=None) as bar,
    ):
        steps = controller.run(args.duration, should_stop=stop_requested, on_step=lambda _: bar.update())
    errors = ", ".join(f"{n}={t.error_norm():.4g}" for n, t in controller.tasks.items())
    stats = controller.stats
    print(
        f"ran {steps} steps ({steps * controller.dt:.3f} s) on {controller.robot.module.name}; "
        f"task errors: {errors or 'none'}; {stats.summary(controller.qp.relaxed_total)}"
        + (f"; log: {controller.log_path}" if controller.log_path else "")
    )
    limit = controller.config.max_failed_share
    if stats.failed_share > limit:
        print(
            f"taskqp: error: the solver failed on {100 * stats.failed_share:.1f} % of the steps, more than "
            f"max_failed_share = {limit:g} ({controller.file})",
            file=sys.stderr,
        )
        return EXIT_FAILED_RUN
    return 0


def _cmd_robots(args: argparse.Namespace) -> int:
    from taskqp.registry import registry
    from taskqp.robot.model import load_robot

    if args.robot is not None:
        from taskqp.robot.describe import describe

        print("\n".join(describe(load_robot(args.robot))))
        return 0
    for entry in registry("robots").entries():
        try:
            robot = load_robot(entry.name)
            detail = f"{robot.nv} joints, frames: {', '.join(robot.module.frames) or '-'}"
        except TaskqpError as exc:
            detail = f"unavailable: {exc}"
        except Exception as exc:  # a module we did not write must not end the listing
            detail = f"unavailable: {type(exc).__name__}: {' '.join(str(exc).split())}"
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

    from taskqp.config import resolved_config
    from taskqp.controller import Controller

    # Built as `taskqp run` builds it (robot module, frames, joints, every entry), but not started.
    controller = Controller.from_yaml(args.config)
    print(yaml.safe_dump(resolved_config(controller.config, controller.file), sort_keys=False), end="")
    return 0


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
    robots = sub.add_parser(
        "robots", help="list registered robot modules, or inspect one (joints, frames, collision pairs)"
    )
    robots.add_argument("robot", nargs="?", help="registered name or module YAML path to inspect")
    robots.set_defaults(func=_cmd_robots)
    sub.add_parser(
        "plugins", help="list registered tasks, constraints, plugins, interfaces, commands"
    ).set_defaults(func=_cmd_plugins)
    sub.add_parser("schema", help="print the JSON Schema of the controller YAML").set_defaults(
        func=_cmd_schema
    )
    config = sub.add_parser("config", help="print a controller YAML with every default filled in")
    config.add_argument("config")
    config.set_defaults(func=_cmd_config)
    add_registered_commands(sub)
    return parser


CORE_COMMANDS = ("run", "robots", "plugins", "schema", "config")


def add_registered_commands(subparsers: Any) -> None:
    """Commands from the ``taskqp.commands`` entry points (``demo``, ``sim``, ``touch`` among them):
    each entry is a function that adds its subparser and sets ``func``."""
    from taskqp.registry import registry

    for entry in registry("commands").entries():
        if entry.name in CORE_COMMANDS:
            raise TaskqpError(f"command {entry.name!r} from {entry.provider!r} would replace a core command")
        entry.load()(subparsers)


def _warnings_to_stderr() -> None:
    """taskqp's warnings (the first solver failure, the first relaxed rows) as one
    ``taskqp: warning: ...`` line each on stderr."""
    warnings.showwarning = lambda message, *_, **__: print(f"taskqp: warning: {message}", file=sys.stderr)
    logger = logging.getLogger("taskqp")
    if not logger.handlers:
        handler = logging.StreamHandler()
        handler.setFormatter(logging.Formatter("taskqp: warning: %(message)s"))
        logger.addHandler(handler)
        logger.setLevel(logging.WARNING)


def main(argv: Sequence[str] | None = None) -> int:
    _warnings_to_stderr()
    try:
        parser = build_parser()
    except TaskqpError as exc:  # a broken or clashing third-party command
        print(f"taskqp: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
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
