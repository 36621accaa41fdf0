"""``taskqp observer``: one command group; each subcommand is a module with ``add_arguments(parser)``
and ``run(args) -> int`` (registered under ``taskqp.commands`` like a third party's)."""

from __future__ import annotations

import importlib
import importlib.util
from typing import Any

SUBCOMMANDS = {
    "collect": "free-motion and evaluation data from robot processes over Zenoh",
    "train": "per-joint models of the free-motion tracking error",
    "evaluate": "false positives, detection and baselines on unseen data",
}


def add_command(subparsers: Any) -> None:
    observer = subparsers.add_parser(
        "observer", help="the learned contact observer: collect, train, evaluate", description=__doc__
    )
    commands = observer.add_subparsers(dest="observer_command", required=True, metavar="COMMAND")
    for name, help_text in SUBCOMMANDS.items():
        module_name = f"taskqp_plugins.observer.{name}"
        if importlib.util.find_spec(module_name) is None:  # a subcommand not installed in this tree
            continue
        module = importlib.import_module(module_name)
        parser = commands.add_parser(name, help=help_text, description=module.__doc__)
        module.add_arguments(parser)
        parser.set_defaults(func=module.run)
