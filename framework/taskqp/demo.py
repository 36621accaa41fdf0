"""``taskqp demo``: the simulated Pepper as a child process, a scripted motion, one touch, a log and a plot.

The robot process runs in lockstep on a free loopback port; the controller talks to it over Zenoh
exactly as to hardware. Whatever happens (end, error, Ctrl+C, SIGTERM), the child is stopped and
waited for before the demo returns.
"""

from __future__ import annotations

import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from taskqp.errors import InterfaceError
from taskqp.sim.cli import etc_dir
from taskqp.stopping import stop_on_signals
from taskqp.zenoh_config import free_loopback_port

DEG = 180.0 / np.pi
ARM = ("LShoulderPitch", "LShoulderRoll", "LElbowYaw", "LElbowRoll")


def start_robot_process(
    port: int, seed: int, *args: str, new_session: bool = True, **popen: Any
) -> subprocess.Popen[bytes]:
    """``taskqp sim pepper --lockstep --port PORT --seed SEED *args``, by default in its own process
    group (a terminal's Ctrl+C reaches us, not it); ``popen``: more ``subprocess.Popen`` arguments."""
    command = [sys.executable, "-m", "taskqp.cli", "sim", "pepper", "--lockstep", "--port", str(port)]
    command += ["--seed", str(seed), *args]
    return subprocess.Popen(command, start_new_session=new_session, **popen)


def stop_robot_process(process: subprocess.Popen[bytes], grace: float = 5.0) -> None:
    """SIGTERM, then SIGKILL after ``grace`` s; always reaped."""
    if process.poll() is None:
        process.send_signal(signal.SIGTERM)
        try:
            process.wait(grace)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait()


def plot(log: Path, figure: Path, touch: tuple[float, float]) -> dict[str, float]:
    """q_d, q and ε = q_d − q of the left arm; returns the figures the demo prints."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import pyarrow.parquet as pq

    table = pq.read_table(log)
    t = np.asarray(table["t"])
    fig, axes = plt.subplots(len(ARM), 2, figsize=(11, 8), sharex=True)
    summary = {}
    in_touch = (t >= touch[0]) & (t <= touch[1])
    for row, joint in enumerate(ARM):
        q_d = np.asarray(table[f"q_d.{joint}"]) * DEG
        q = np.asarray(table[f"q.{joint}"]) * DEG
        error = q_d - q
        axes[row, 0].plot(t, q_d, label="q_d (command)")
        axes[row, 0].plot(t, q, label="q (encoder)", alpha=0.8)
        axes[row, 0].set_ylabel(f"{joint} [°]")
        axes[row, 1].plot(t, error, color="tab:red")
        axes[row, 1].set_ylabel("ε = q_d − q [°]")
        for ax in axes[row]:
            ax.axvspan(*touch, color="tab:orange", alpha=0.15)
            ax.grid(alpha=0.3)
        free = ~in_touch & (t > 0.5)
        summary[f"{joint} free |ε| p95 [°]"] = float(np.percentile(np.abs(error[free]), 95))
        summary[f"{joint} touch |ε| max [°]"] = (
            float(np.max(np.abs(error[in_touch]))) if in_touch.any() else 0.0
        )
    axes[0, 0].legend(loc="upper right", fontsize=8)
    axes[-1, 0].set_xlabel("t [s]")
    axes[-1, 1].set_xlabel("t [s]")
    fig.suptitle("taskqp demo: Pepper's left arm on the simulated robot; orange: a 10 N push on the forearm")
    fig.tight_layout()
    figure.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(figure, dpi=110)
    plt.close(fig)
    return summary


def add_command(subparsers: Any) -> None:
    """``taskqp demo``: registered under ``taskqp.commands``."""
    demo = subparsers.add_parser(
        "demo", help="simulated Pepper over Zenoh: a scripted motion, one touch, log and plot"
    )
    demo.add_argument("--out", default="out/demo", help="folder for the log and the plot (default out/demo)")
    demo.add_argument("--seed", type=int, default=0, help="the robot's encoder noise seed")
    demo.add_argument("--record", metavar="FILE.mp4", help="also record a video of the robot")
    demo.set_defaults(func=lambda args: run_demo(Path(args.out), seed=args.seed, record=args.record))


def run_demo(out: Path, seed: int = 0, record: str | None = None) -> int:
    # Imported here: every `taskqp` command loads this module to add `demo`, and MuJoCo (under the
    # scenario) must not be imported before `taskqp sim --record` has chosen its GL backend.
    from taskqp.config import load_controller_config
    from taskqp.controller import Controller
    from taskqp.sim.scenario import Scenario

    etc = etc_dir()
    config, file = load_controller_config(etc / "demo.yaml")
    scenario_path = etc / "scenarios" / "demo_touch.yaml"
    touch = Scenario.load(scenario_path).touches[0]
    port = free_loopback_port()
    config = config.model_copy(
        update={"interface": {**config.interface, "endpoint": f"tcp/127.0.0.1:{port}"}}
    )
    out.mkdir(parents=True, exist_ok=True)
    log = out / "demo.parquet"
    with stop_on_signals() as stop_requested:
        robot = start_robot_process(
            port, seed, "--scenario", str(scenario_path), *(("--record", record) if record else ())
        )
        started = time.perf_counter()
        try:
            controller = Controller(config, file=file, log_path=str(log))
            steps = controller.run(should_stop=lambda: stop_requested() or robot.poll() is not None)
        except InterfaceError:
            if robot.poll() is not None:
                raise InterfaceError(f"the robot process exited with code {robot.returncode}") from None
            raise
        finally:
            stop_robot_process(robot)
        interrupted = stop_requested()
    if interrupted:
        print("taskqp demo: interrupted; robot process stopped", file=sys.stderr)
        return 130
    wall = time.perf_counter() - started
    figure = out / "demo.png"
    summary = plot(log, figure, (touch.onset, touch.onset + touch.duration))
    print(
        f"ran {steps} cycles ({steps * controller.dt:.1f} s of robot time) in {wall:.1f} s; "
        f"solver failures: {controller.solver_failures}"
    )
    for key, value in summary.items():
        print(f"  {key:32s} {value:6.2f}")
    video = f"\nvideo: {record}" if record and Path(record).is_file() else ""
    print(f"log: {log}\nplot: {figure}{video}")
    return 0
