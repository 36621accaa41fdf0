"""``taskqp plot LOG COLUMN... [--out PNG]``: logged columns against time, one panel per pattern
(shell-style globs such as ``'contact_observer.r.*'``), with the spans where truth shows a contact or
an applied push shaded when the log has the ``interface.truth.*`` columns."""

from __future__ import annotations

import argparse
import fnmatch
from pathlib import Path
from typing import Any

import numpy as np

from taskqp.errors import ConfigError


def add_command(subparsers: Any) -> None:
    parser = subparsers.add_parser("plot", help="plot logged columns (glob patterns) against time, to a PNG")
    parser.add_argument("log", help="a taskqp Parquet log")
    parser.add_argument("columns", nargs="+", metavar="COLUMN", help="column names or glob patterns")
    parser.add_argument("--out", help="PNG to write (default: the log's name with .png)")
    parser.set_defaults(func=run)


def read(path: Path) -> dict[str, np.ndarray]:
    import pyarrow as pa
    import pyarrow.parquet as pq

    try:
        table = pq.read_table(path)
    except FileNotFoundError:
        raise ConfigError("file not found", file=str(path)) from None
    except (pa.ArrowException, OSError) as exc:
        raise ConfigError(f"not a readable Parquet log ({exc})", file=str(path)) from None
    if "t" not in table.column_names:
        raise ConfigError("no 't' column: not a taskqp log", file=str(path))
    return {name: table[name].to_numpy() for name in table.column_names}


def select(names: list[str], patterns: list[str], file: str) -> list[list[str]]:
    """The columns of each pattern, in log order; a pattern matching nothing is an error."""
    groups = []
    for pattern in patterns:
        matched = [n for n in names if fnmatch.fnmatchcase(n, pattern)]
        if not matched:
            close = [n for n in names if pattern.split("*")[0].split(".")[0] in n][:6]
            hint = f"; e.g. {', '.join(close)}" if close else ""
            raise ConfigError(f"no column matches {pattern!r}{hint}", file=file)
        groups.append(matched)
    return groups


def plot(log: dict[str, np.ndarray], groups: list[list[str]], patterns: list[str], out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from taskqp.experiment.metrics import segments, summed

    t = np.asarray(log["t"], dtype=float)
    force = summed(log, "contact", len(t)) + summed(log, "external", len(t))
    spans = [(t[a], t[min(b, len(t) - 1)]) for a, b in segments(force > 0.0)]
    fig, axes = plt.subplots(
        len(groups), 1, figsize=(10, 2.2 + 2.0 * len(groups)), sharex=True, squeeze=False
    )
    for ax, columns, pattern in zip(axes[:, 0], groups, patterns, strict=True):
        for name in columns:
            ax.plot(t, np.asarray(log[name], dtype=float), label=name, linewidth=1)
        for start, stop in spans:
            ax.axvspan(start, stop, color="tab:orange", alpha=0.15)
        ax.set_ylabel(pattern, fontsize=8)
        ax.grid(alpha=0.3)
        if len(columns) <= 12:
            ax.legend(loc="upper right", fontsize=7)
    axes[-1, 0].set_xlabel("t [s]")
    if spans:
        axes[0, 0].set_title("shaded: contact or push in truth", fontsize=9)
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)


def run(args: argparse.Namespace) -> int:
    path = Path(args.log)
    log = read(path)
    groups = select(list(log), args.columns, str(path))
    out = Path(args.out) if args.out else path.with_suffix(".png")
    plot(log, groups, args.columns, out)
    print(f"plot: {out}")
    return 0
