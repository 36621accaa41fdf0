"""Figures in the manner of the paper's Fig. 5 and 6: for one joint, the desired position of each
condition, the observer's residual r with its ±δ (dashed), and the force that really acted (truth), with
the onsets of contacts and pushes from truth as dotted lines in each condition's colour."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np

from taskqp.experiment.metrics import segments, summed

DEG = 180.0 / np.pi


def onsets(log: Mapping[str, np.ndarray]) -> list[float]:
    """s: starts of contact with the surroundings and of applied pushes, from truth."""
    t, n = np.asarray(log["t"]), len(log["t"])
    force = summed(log, "contact", n) + summed(log, "external", n)
    return [float(t[start]) for start, _ in segments(force > 0.0)]


def comparison(
    logs: Mapping[str, Mapping[str, np.ndarray]],
    joint: str,
    observer: str,
    path: Path,
    title: str,
) -> None:
    """One PNG: q_d of ``joint`` for every condition, r ± δ where an observer ran (δ as it logged it),
    the true force."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(3, 1, figsize=(10, 7.5), sharex=True)
    residual, threshold = f"{observer}.r.{joint}", f"{observer}.delta.{joint}"
    for name, log in logs.items():
        t = np.asarray(log["t"])
        (line,) = axes[0].plot(t, np.asarray(log[f"q_d.{joint}"]) * DEG, label=f"q_d, {name}")
        if residual in log:
            axes[1].plot(t, np.asarray(log[residual]) * DEG, color=line.get_color(), label=name)
        if threshold in log:
            delta = np.asarray(log[threshold]) * DEG
            for sign in (-1, 1):
                axes[1].plot(t, sign * delta, color=line.get_color(), linestyle="--", linewidth=1)
        n = len(t)
        force = summed(log, "contact", n) + summed(log, "external", n)
        axes[2].plot(t, force, color=line.get_color(), label=name)
        for onset in onsets(log):
            for ax in axes:
                ax.axvline(onset, color=line.get_color(), linestyle=":", linewidth=1.2)
    for ax in axes:
        ax.grid(alpha=0.3)
        ax.legend(loc="upper right", fontsize=8)
    axes[0].set_ylabel(f"{joint} q_d [°]")
    axes[1].set_ylabel("r [°] (dashed: ±δ)")
    axes[2].set_ylabel("true force [N]")
    axes[2].set_xlabel("t [s]")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
