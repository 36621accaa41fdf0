"""bench.json → docs/performance.md and its two plots (step time against DoF and against pairs)."""

from __future__ import annotations

import os
import platform
from pathlib import Path
from typing import Any

from taskqp.controller import STAGES


def machine() -> dict[str, Any]:
    """What the figures were measured on: CPU, cores, memory, load, library versions."""
    from importlib.metadata import PackageNotFoundError, version

    cpu = "unknown"
    info = Path("/proc/cpuinfo")
    if info.exists():
        for line in info.read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    memory = 0.0
    meminfo = Path("/proc/meminfo")
    if meminfo.exists():
        memory = int(meminfo.read_text().split()[1]) / 2**20
    versions: dict[str, str | None] = {}
    for package in ("pin", "coal", "proxsuite", "daqp", "numpy", "mujoco", "eclipse-zenoh", "pin-pink"):
        try:
            versions[package] = version(package)
        except PackageNotFoundError:
            versions[package] = None
    return {
        "cpu": cpu,
        "cores": os.cpu_count(),
        "memory_gib": round(memory, 1),
        "system": f"{platform.system()} {platform.release()}",
        "python": platform.python_version(),
        "load_average": list(os.getloadavg()),
        "versions": versions,
    }


def _fmt(x: Any, digits: int = 0) -> str:
    return "—" if x is None else f"{x:.{digits}f}"


def _case_table(report: dict[str, Any]) -> list[str]:
    lines = [
        "| case | DoF | pairs | step median | p99 | max | floor median | step / floor | failed steps |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for name, c in report["cases"].items():
        lines.append(
            f"| `{name}` | {c['dof']} | {c['pairs']} | {_fmt(c['median_us'])} | {_fmt(c['p99_us'])} | "
            f"{_fmt(c['max_us'])} | {_fmt(c['floor_median_us'], 1)} | {_fmt(c['ratio'], 2)} | "
            f"{c['solver_failures']} |"
        )
    return lines


def _stage_table(report: dict[str, Any]) -> list[str]:
    lines = ["| case | " + " | ".join(STAGES) + " | floor: kinematics | distances | solve | dynamics |"]
    lines.append("|---" * (len(STAGES) + 5) + "|")
    for name, c in report["cases"].items():
        cells = [_fmt(c["stages"][s]["median_us"], 1) for s in STAGES]
        cells += [_fmt(c["floor_stages"][s], 1) for s in ("kinematics", "distances", "solve", "dynamics")]
        lines.append(f"| `{name}` | " + " | ".join(cells) + " |")
    return lines


def _peer_table(report: dict[str, Any]) -> list[str]:
    peers = report["peers"]
    names = sorted({case for results in peers.values() for case in results})
    if not names:
        return ["(peers not run)"]
    lines = [
        "| problem | taskqp | TSID | pink | taskqp / TSID | pink / taskqp | hand error: taskqp, TSID, pink |",
        "|---|---|---|---|---|---|---|",
    ]
    for name in names:
        ours = report["cases"][name]
        tsid, pink = peers.get("tsid", {}).get(name, {}), peers.get("pink", {}).get(name, {})

        def cell(r: dict[str, Any]) -> str:
            return r["error"] if "error" in r else f"{r['median_us']:.0f} / {r['p99_us']:.0f}"

        def err(r: dict[str, Any]) -> str:
            return f"{r['hand_error_m'] * 1e3:.2f}" if "hand_error_m" in r else "—"

        ratio_t = ours["median_us"] / tsid["median_us"] if "median_us" in tsid else None
        ratio_p = pink["median_us"] / ours["median_us"] if "median_us" in pink else None
        lines.append(
            f"| `{name}` | {ours['median_us']:.0f} / {ours['p99_us']:.0f} | {cell(tsid) if tsid else '—'} | "
            f"{cell(pink) if pink else '—'} | {_fmt(ratio_t, 2)} | {_fmt(ratio_p, 2)} | "
            f"{err(ours)} / {err(tsid)} / {err(pink)} mm |"
        )
    return lines


def _backend_table(report: dict[str, Any]) -> list[str]:
    if not report["backends"]:
        return ["(backends not run)"]
    labels = list(next(iter(report["backends"].values())))
    lines = ["| problem | " + " | ".join(labels) + " |", "|---" * (len(labels) + 1) + "|"]
    for name, results in report["backends"].items():
        cells = []
        for label in labels:
            r = results[label]
            if "error" in r:
                cells.append("n/a")
            else:
                failed = f", {r['failed']} failed" if r["failed"] else ""
                cells.append(f"{r['median_us']:.0f} / {r['p99_us']:.0f}{failed}")
        lines.append(f"| `{name}` | " + " | ".join(cells) + " |")
    return lines


# Issue 9's "done when", measured on the machine of the run (µs, ratios, real-time factor).
TARGET_FULL_MEDIAN_US, TARGET_FULL_P99_US = 150.0, 500.0
TARGET_FLOOR_RATIO = 2.5
TARGET_TSID_RATIO, TARGET_PINK_RATIO = 1.5, 3.0
TARGET_LOCKSTEP_FACTOR = 50.0


def _verdict(ok: bool) -> str:
    return "met" if ok else "**not met**"


def _targets(report: dict[str, Any]) -> list[str]:
    """One line per target of issue 9, from this run's figures."""
    cases, lines = report["cases"], []
    full = cases.get("pepper_full")
    if full is not None:
        plugins = ", ".join(full["plugins"]) or "no plugins"
        ok = full["median_us"] <= TARGET_FULL_MEDIAN_US and full["p99_us"] <= TARGET_FULL_P99_US
        lines.append(
            f"- `pepper_full` ({plugins}) median ≤ {TARGET_FULL_MEDIAN_US:.0f} µs and p99 ≤ "
            f"{TARGET_FULL_P99_US:.0f} µs: {full['median_us']:.0f} / {full['p99_us']:.0f} µs, {_verdict(ok)}."
        )
    if cases:
        worst = max(cases, key=lambda n: cases[n]["ratio"])
        over = [n for n, c in cases.items() if c["ratio"] > TARGET_FLOOR_RATIO]
        lines.append(
            f"- step / floor ≤ {TARGET_FLOOR_RATIO} for every case: {len(cases) - len(over)} of {len(cases)} "
            f"cases; the worst `{worst}` at {cases[worst]['ratio']:.2f}, {_verdict(not over)}."
        )
    for name, tsid in sorted(report["peers"].get("tsid", {}).items()):
        pink = report["peers"].get("pink", {}).get(name, {})
        if "median_us" not in tsid or "median_us" not in pink:
            continue
        ours = cases[name]["median_us"]
        to_tsid, pink_to_us = ours / tsid["median_us"], pink["median_us"] / ours
        lines.append(
            f"- `{name}`: taskqp / TSID ≤ {TARGET_TSID_RATIO} and pink / taskqp ≥ {TARGET_PINK_RATIO}: "
            f"{to_tsid:.2f} and {pink_to_us:.2f}, {_verdict(to_tsid <= TARGET_TSID_RATIO)} and "
            f"{_verdict(pink_to_us >= TARGET_PINK_RATIO)}."
        )
    link = report.get("link") or {}
    lockstep = {
        k: r["realtime_factor"]
        for k, r in link.items()
        if k.startswith("lockstep") and isinstance(r, dict) and "realtime_factor" in r
    }
    if lockstep:
        best = max(lockstep, key=lockstep.__getitem__)
        physics = link.get("sim_step_median_us")
        cycle_us = 1e6 * cases["pepper_full"]["timestep"] if "pepper_full" in cases else None
        ceiling = (
            f"; the physics alone (`SimRobot.step`, {physics:.0f} µs a cycle) caps it at "
            f"{cycle_us / physics:.0f}×"
            if physics and cycle_us
            else ""
        )
        lines.append(
            f"- pepper lockstep ≥ {TARGET_LOCKSTEP_FACTOR:.0f}× real time at 12 ms: {lockstep[best]:.1f}× "
            f"(`{best}`){ceiling}, {_verdict(lockstep[best] >= TARGET_LOCKSTEP_FACTOR)}."
        )
    return lines or ["(nothing measured)"]


def plot(report: dict[str, Any], folder: Path) -> list[Path]:
    """``performance-dof.png`` and ``performance-pairs.png`` in ``folder``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cases = report["cases"]
    made = []
    fig, ax = plt.subplots(figsize=(6.5, 4))
    free = sorted((c["dof"], n) for n, c in cases.items() if c["pairs"] == 0)
    if free:
        dof = [d for d, _ in free]
        ax.plot(dof, [cases[n]["median_us"] for _, n in free], "o-", label="taskqp step, median")
        ax.plot(dof, [cases[n]["p99_us"] for _, n in free], "o:", label="taskqp step, p99")
        ax.plot(dof, [cases[n]["floor_median_us"] for _, n in free], "s--", label="floor (raw calls), median")
        for peer, marker in (("tsid", "^"), ("pink", "v")):
            points = [
                (cases[n]["dof"], r["median_us"])
                for n, r in report["peers"].get(peer, {}).items()
                if "median_us" in r
            ]
            if points:
                ax.plot(
                    *zip(*sorted(points), strict=True),
                    marker,
                    ms=9,
                    label=f"{peer.upper() if peer == 'tsid' else peer}, median",
                )
        for d, n in free:
            ax.annotate(
                cases[n]["robot"],
                (d, cases[n]["median_us"]),
                textcoords="offset points",
                xytext=(4, 4),
                fontsize=8,
            )
    ax.set_xlabel("controlled joints (DoF)")
    ax.set_ylabel("µs per step")
    ax.set_yscale("log")
    ax.set_title("step time against DoF (no self-collision pairs)")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    fig.tight_layout()
    made.append(folder / "performance-dof.png")
    fig.savefig(made[-1], dpi=100)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(6.5, 4))
    groups: dict[str, list[tuple[int, str]]] = {}
    for n, c in cases.items():
        if not (c["plugins"] or c["missing_plugins"]):  # pepper_full is another problem
            groups.setdefault(f"{c['robot']} ({c['dof']} DoF)", []).append((c["pairs"], n))
    for label, members in groups.items():
        members.sort()
        if len(members) < 2:
            continue
        line = ax.plot(
            [p for p, _ in members], [cases[n]["median_us"] for _, n in members], "o-", label=f"{label}: step"
        )
        ax.plot(
            [p for p, _ in members],
            [cases[n]["floor_median_us"] for _, n in members],
            "s--",
            color=line[0].get_color(),
            label=f"{label}: floor",
        )
    ax.set_xlabel("self-collision geometry pairs")
    ax.set_ylabel("µs per step, median")
    ax.set_title("step time against the number of collision pairs")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    made.append(folder / "performance-pairs.png")
    fig.savefig(made[-1], dpi=100)
    plt.close(fig)
    return made


def markdown(report: dict[str, Any]) -> str:
    m = report["machine"]
    link = report.get("link") or {}
    v = m["versions"]
    quick = " (`--quick`)" if report["settings"]["quick"] else ""
    missing = report["cases"].get("pepper_full", {}).get("missing_plugins")
    models = report["settings"].get("observer_models")
    observer = f"trained models from {models}" if models else "the raw-threshold kind"
    full = (
        f" (without {', '.join(missing)}: not registered in this install)."
        if missing
        else f", the contact observer ({observer}) and compliance."
    )
    lines = [
        "# Performance",
        "",
        "<!-- Generated by `taskqp bench --docs docs/performance.md`; edit taskqp/bench/report.py -->",
        "",
        "What one control step costs, against what the libraries underneath cost on the same trajectory",
        "(the *floor*), against other QP backends on the same problems and against TSID and pink on the",
        "same problem, all measured in one run of `taskqp bench` (code: `framework/taskqp/bench/`).",
        "",
        "## Against the targets (issue 9), this run",
        "",
        *_targets(report),
        "",
        "## Machine and run",
        "",
        f"- {m['cpu']}, {m['cores']} cores, {m['memory_gib']} GiB; {m['system']}; Python {m['python']}.",
        "- " + ", ".join(f"{k} {x}" for k, x in v.items()) + ".",
        f"- {report['settings']['steps']} steps per case{quick};"
        f" load average at start {', '.join(f'{x:.1f}' for x in m['load_average'])},"
        f" at the end {', '.join(f'{x:.1f}' for x in report['settings']['load_average_end'])}.",
        "- The machine is shared: absolute figures move by up to 2× between runs. Compare ratios within one",
        "  run, not figures across runs.",
        "",
        "## Controller step and floor",
        "",
        "Each case: posture + a frame task + `joint_limits` (+ `self_collision` over the first N",
        "geometry pairs of the robot module), the frame target on a moving curve, kinematic interface,",
        "Parquet log on, default backend (persistent proxsuite). pepper: `position` task on `l_wrist`",
        "sweeping near the body, 12 ms; panda and talos: `transform` task on the hand following a 5 cm",
        f"circle at 0.1 m/s, posture weight 1e-3, 5 ms. `pepper_full` is all joints with 10 pairs{full}",
        "",
        "The **floor** replays the same trajectory's raw library calls, step by step: pinocchio kinematics",
        "at the recorded (q, q̇) (forward kinematics, joint Jacobians, frame placements, the hand's Jacobian",
        "and drift), coal distances of the case's pairs, the solver library on that step's own QP",
        "with the same warm start (its solutions match the controller's: `solution_gap` in bench.json), and",
        "RNEA. µs, one run; failed steps are QPs the controller could not solve (it held the command):",
        "",
        *_case_table(report),
        "",
        "Per stage (medians, µs; `Controller.timings`), and the floor's parts:",
        "",
        *_stage_table(report),
        "",
        "![step time against DoF](performance-dof.png)",
        "![step time against collision pairs](performance-pairs.png)",
        "",
        "## QP backends on the same problems",
        "",
        "Each case's recorded QPs, in order, through taskqp's solver layer (µs per solve, median / p99):",
        "`proxsuite` persistent and warm-started, `proxsuite_one_shot` (`qpsolvers:proxqp`, created every",
        "call), `daqp` (native, warm-started active set), `quadprog` and `osqp` through qpsolvers.",
        "",
        *_backend_table(report),
        "",
        "## Against TSID and pink, same problem, same run",
        "",
        "Posture (weight 1e-3, stiffness 10) + 6-D hand task (stiffness 400, critical damping) + joint",
        "limits on panda (7 joints, fingers locked) and talos (32 joints, fixed pelvis), the same target",
        "motion, start posture, timestep and number of steps. TSID 1.7.1 runs at the acceleration level",
        "like taskqp (`TaskSE3Equality`, `TaskJointPosture`, `TaskJointPosVelAccBounds` with the module's",
        "limits, eiquadprog) in a venv of its own with pinocchio 3.4 (its wheels need it), as a subprocess",
        "of the same run. pink is velocity-level IK (`FrameTask`, `PostureTask`, configuration and",
        "velocity limits, DAQP). µs per step, median / p99; hand position error after each step, mean:",
        "",
        *_peer_table(report),
        "",
        "## The robot link",
        "",
    ]
    if link:
        lines += [
            "The `pepper_full` controller against the MuJoCo robot process (`taskqp.sim.process pepper`)",
            "over Zenoh on loopback, 12 ms cycle; each row a fresh pair of processes (µs: median / p99):",
            "",
            "| clock | cycles/s | real-time factor | round trip | one-way latency | period error "
            "| CPU per cycle | RSS |",
            "|---|---|---|---|---|---|---|---|",
        ]
        for label, r in link.items():
            if not isinstance(r, dict):
                continue
            if "error" in r:
                lines.append(f"| {label} | {r['error']} | | | | | | |")
                continue
            period = (
                f"{_fmt(r.get('period_error_median_us'))} / {_fmt(r.get('period_error_p99_us'))}"
                if "period_error_median_us" in r
                else "—"
            )
            lines.append(
                f"| {label} | {r['cycles_per_s']:.0f} | {r['realtime_factor']:.1f}× | "
                f"{_fmt(r['round_trip_median_us'])} / {_fmt(r['round_trip_p99_us'])} | "
                f"{_fmt(r['one_way_median_us'])} / {_fmt(r['one_way_p99_us'])} | {period} | "
                f"{_fmt(r.get('controller_cpu_us'))} / {_fmt(r.get('robot_cpu_us'))} µs | "
                f"{r['controller_rss_mib']:.0f} / {r['robot_rss_mib']:.0f} MiB (controller / robot) |"
            )
        lines += [
            "",
            f"`SimRobot.step` alone (12 physics steps, in process): {_fmt(link.get('sim_step_median_us'))} /"
            f" {_fmt(link.get('sim_step_p99_us'))} µs: with the controller's answer overlapping the next",
            "cycle's physics (protocol.md), a lockstep cycle costs the larger of the two, not their sum,",
            "while two free cores run them; CPU per cycle (all threads, controller / robot) is what both",
            "processes ask of the cores, so on a machine whose cores are busy the cycle tends to their sum.",
        ]
    else:
        lines.append("(not run)")
    lines += [
        "",
        'Observer training time: see docs/observer.md ("Training time (measured)").',
        "",
        "## Regenerating",
        "",
        "```sh",
        "pip install -e '.[bench]'",
        "taskqp bench --out out/bench --docs docs/performance.md    # ~5 min; --quick: < 3 min",
        "```",
        "",
    ]
    return "\n".join(lines)


def write_docs(report: dict[str, Any], path: Path) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    plot(report, path.parent)
    path.write_text(markdown(report))
