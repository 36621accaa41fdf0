"""``taskqp observer collect``: free-motion (and evaluation) data from robot processes over Zenoh.

Each worker starts its own ``taskqp sim pepper --lockstep`` child under its own key prefix
(``taskqp/pepper-w<K>/``) on a free loopback port, and runs the real controller against it (the
free-motion YAML with its ``random_posture`` plugin), reading the simulator's ground truth too. Rows
pair what the controller sent at cycle k with the encoder reading that answers it (cycle k + L + 1,
:func:`~taskqp_plugins.observer.features.measurement_offset`, L from the robot's ``info``). Workers write
Parquet shards; the parent lists each complete shard in the manifest (:mod:`.dataset`).
"""

from __future__ import annotations

import argparse
import contextlib
import ctypes
import math
import multiprocessing as mp
import os
import queue
import signal
import subprocess
import sys
import time
from collections import deque
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

import taskqp
from taskqp.errors import ConfigError, TaskqpError
from taskqp.stopping import stop_on_signals
from taskqp_plugins.observer import dataset
from taskqp_plugins.observer.scenarios import SCENARIOS, CollectScenario

ARM_JOINTS = ("LShoulderPitch", "LShoulderRoll", "LElbowYaw", "LElbowRoll", "LWristYaw")  # candidates
DEFAULT_JOINTS = ARM_JOINTS[:4]  # the paper's monitored joints
SHARD_SECONDS = 120.0  # s of robot time per shard: a crash loses at most this much per worker
_CONTACT_TOL = 1e-6  # N
_SEED_STRIDE = 1000  # worker w of seed s runs plugin and encoder seed s·1000 + w + scenario offset


def _etc() -> Path:
    from taskqp.sim.cli import etc_dir

    return etc_dir()


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--out", required=True, help="dataset directory (must not hold a dataset yet)")
    parser.add_argument(
        "--scenario", choices=sorted(SCENARIOS), default="train", help="what to record (default train)"
    )
    parser.add_argument(
        "--duration", type=float, help="s of robot time (default: the scenario's; train 2700)"
    )
    parser.add_argument("--seed", type=int, default=0, help="base seed (default 0)")
    parser.add_argument("--workers", type=int, default=1, help="robot processes in parallel (default 1)")
    parser.add_argument(
        "--joints", nargs="+", default=list(DEFAULT_JOINTS), help="monitored joints that move (default: 4)"
    )
    parser.add_argument("--config", help="controller YAML (default etc/pepper_random_free_motion.yaml)")
    parser.add_argument("--sim-config", help="simulator YAML (default etc/sim/pepper.yaml)")
    parser.add_argument(
        "--shard-seconds", type=float, default=SHARD_SECONDS, help="s of robot time per shard"
    )
    parser.add_argument(
        "--with-features",
        action="store_true",
        help="also store the features computed live during collection (feature.* columns)",
    )
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


@dataclass(frozen=True)
class Plan:
    """One worker's job."""

    worker: int
    seed: int
    rows: int
    out: Path
    scenario: str
    joints: tuple[str, ...]
    config: Path
    sim_config: Path
    shard_rows: int
    with_features: bool


def run(args: argparse.Namespace) -> int:
    scenario = SCENARIOS[args.scenario]
    duration = args.duration if args.duration is not None else scenario.default_duration
    if not duration > 0 or args.workers < 1 or not args.shard_seconds > 0:
        raise ConfigError("--duration and --shard-seconds must be positive, --workers at least 1")
    config = Path(args.config) if args.config else _etc() / "pepper_random_free_motion.yaml"
    sim_path = Path(args.sim_config) if args.sim_config else _etc() / "sim" / "pepper.yaml"
    for joint in args.joints:
        if joint not in ARM_JOINTS:
            raise ConfigError(f"--joints: {joint!r} is not a left-arm joint ({', '.join(ARM_JOINTS)})")
    from taskqp.sim.config import SimConfig

    sim = SimConfig.load(sim_path)
    dt = sim.control_dt
    total = round(duration / dt)
    out = Path(args.out)
    manifest = dataset.Manifest.create(
        out,
        joints=list(args.joints),
        arm_joints=list(ARM_JOINTS),
        dt=dt,
        latency_cycles=sim.latency_cycles,
        latency_source="simulator config (until a robot reports it)",
        measurement_offset=sim.latency_cycles + 1,
        scenario=scenario.name,
        description=scenario.description,
        seed=args.seed,
        workers=args.workers,
        rows_requested=total,
        sim=sim.model_dump(mode="json") | {"file": str(sim_path.resolve())},
        controller_config=str(config.resolve()),
        taskqp_version=taskqp.__version__,
        columns=dataset.columns(ARM_JOINTS),
        dropped_contact=0,
    )
    shares = [total // args.workers + (1 if w < total % args.workers else 0) for w in range(args.workers)]
    plans = [
        Plan(
            worker=w,
            seed=(args.seed * _SEED_STRIDE + w) + scenario.seed_offset,
            rows=shares[w],
            out=out,
            scenario=scenario.name,
            joints=tuple(args.joints),
            config=config,
            sim_config=sim_path,
            shard_rows=max(1, round(args.shard_seconds / dt)),
            with_features=args.with_features,
        )
        for w in range(args.workers)
    ]
    return _supervise(plans, manifest, total, progress=not args.no_progress)


def _supervise(plans: list[Plan], manifest: dataset.Manifest, total: int, progress: bool) -> int:
    """Start the workers, list their shards as they come, report."""
    from tqdm import tqdm

    ctx = mp.get_context("spawn")  # no fork of a process that may hold Zenoh threads
    messages: Any = ctx.Queue()
    workers = [
        ctx.Process(target=_worker_main, args=(plan, messages, os.getpid()), daemon=True) for plan in plans
    ]
    started = time.perf_counter()
    bar = tqdm(total=total, unit="row", disable=not progress, smoothing=0.05)
    done: dict[int, dict[str, Any]] = {}
    failure: str | None = None
    latencies: set[tuple[int, str]] = set()
    # Ctrl+C (which also reaches the robot processes, in our process group) or SIGTERM: stop, keep the
    # shards listed so far.
    with stop_on_signals() as stop_requested:
        for process in workers:
            process.start()
        try:
            while len(done) < len(workers) and failure is None and not stop_requested():
                try:
                    kind, worker, payload = messages.get(timeout=0.5)
                except queue.Empty:
                    dead = [p for i, p in enumerate(workers) if i not in done and not p.is_alive()]
                    if dead:
                        failure = f"worker exited with code {dead[0].exitcode} without reporting"
                    continue
                if kind == "progress":
                    bar.update(payload)
                elif kind == "latency":
                    latencies.add(payload)
                    if len({lat for lat, _ in latencies}) > 1:
                        failure = f"robot processes report different latencies: {sorted(latencies)}"
                    manifest.data["latency_cycles"], manifest.data["latency_source"] = payload
                    manifest.data["measurement_offset"] = payload[0] + 1
                    manifest.save()
                elif kind == "shard":
                    manifest.data["dropped_contact"] += payload["dropped_contact"]
                    manifest.add_shard(payload)
                elif kind == "done":
                    done[worker] = payload
                elif kind == "error":
                    failure = f"worker {worker}: {payload}"
        finally:
            if stop_requested():
                failure = "interrupted"
            bar.close()
            for process in workers:
                if process.is_alive() and failure is not None:
                    process.terminate()
                process.join(30)
    wall = time.perf_counter() - started
    if failure is not None:
        shards = len(manifest.data["shards"])
        print(
            f"taskqp observer collect: {failure}; {shards} complete shards kept in {manifest.directory}",
            file=sys.stderr,
        )
        return 130 if failure == "interrupted" else 2
    pushes = [push | {"worker": w} for w, d in sorted(done.items()) for push in d.pop("push_log")]
    if pushes:  # push_id and worker identify a push's rows (``worker_of(episode)``)
        manifest.data["pushes"] = pushes
    stats = _summary(done, wall)
    manifest.data["collection"] = stats
    from taskqp.robot.model import load_robot
    from taskqp_plugins.observer.coverage import coverage_report

    robot = load_robot("pepper")
    joints = manifest.data["joints"]
    limits = {
        j: (float(robot.limits.lower[robot.joint_index(j)]), float(robot.limits.upper[robot.joint_index(j)]))
        for j in joints
    }
    table, _ = dataset.read_dataset(manifest.directory, ["episode", *(f"q_d.{j}" for j in joints)])
    runs = dataset.worker_of(np.asarray(table["episode"]))
    manifest.data["coverage"] = coverage_report(table, joints, limits, manifest.data["dt"], runs)
    manifest.save()
    _print_summary(manifest.data, manifest.directory)
    return 0


def _summary(done: dict[int, dict[str, Any]], wall: float) -> dict[str, Any]:
    cycles = sum(d["cycles"] for d in done.values())
    rows = sum(d["rows"] for d in done.values())
    return {
        "wall_s": wall,
        "cycles": cycles,
        "rows": rows,
        "cycles_per_s": cycles / wall if wall > 0 else math.nan,
        "dropped_contact": sum(d["dropped_contact"] for d in done.values()),
        "dropped_no_truth": sum(d["dropped_no_truth"] for d in done.values()),
        "contact_rows": sum(d["contact_rows"] for d in done.values()),
        "saturated_rows": {
            j: sum(d["saturated"][j] for d in done.values()) for j in next(iter(done.values()))["saturated"]
        },
        "pushes": sum(d["pushes"] for d in done.values()),
        "unclear_setpoints": sum(d["unclear"] for d in done.values()),
        "per_worker": {str(w): d for w, d in sorted(done.items())},
    }


def _print_summary(data: dict[str, Any], directory: Path) -> None:
    c = data["collection"]
    print(
        f"collected {c['rows']} rows ({c['cycles']} cycles, {c['wall_s']:.1f} s wall, "
        f"{c['cycles_per_s']:.0f} cycles/s, {data['workers']} workers) into {directory}"
    )
    print(f"  dropped for contact: {c['dropped_contact']}, without truth: {c['dropped_no_truth']}")
    print("  saturated rows: " + ", ".join(f"{j} {n}" for j, n in c["saturated_rows"].items()))
    for joint, cov in data["coverage"].items():
        print(
            f"  {joint}: range covered {100 * cov['covered']:.0f}%, travel balance {cov['balance']:.2f}, "
            f"reversals/min {cov['reversals_per_min']:.1f}"
        )


def external_joint_torque(
    model: Any, data: Any, q: np.ndarray, external: dict[str, np.ndarray], com: dict[str, np.ndarray]
) -> np.ndarray:
    """N·m, Jᵀf of external wrenches as the simulator's truth gives them: per link (force N, torque N·m
    about the link's centre of mass), world frame; ``com`` is each link's centre of mass in its frame
    (m). ``model``/``data``: pinocchio, joints in the truth's order; ``q`` the true angles (rad)."""
    import pinocchio as pin

    tau = np.zeros(model.nv)
    if not external:
        return tau
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    for link, wrench in external.items():
        frame = model.getFrameId(link)
        placement = data.oMf[frame]
        force = wrench[:3]
        lever = placement.act(com[link]) - placement.translation
        torque = wrench[3:] + np.cross(lever, force)  # about the frame origin
        jacobian = pin.getFrameJacobian(model, data, frame, pin.LOCAL_WORLD_ALIGNED)
        tau += jacobian.T @ np.concatenate([force, torque])
    return tau


# -- the worker (its own process) -----------------------------------------------------------------------
def _die_with_parent() -> None:
    """Child side of Popen: SIGTERM when the worker dies, even by SIGKILL (Linux)."""
    with contextlib.suppress(Exception):
        ctypes.CDLL(None).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG


def _worker_main(plan: Plan, messages: Any, parent: int) -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent decides; it terminates us
    _die_with_parent()
    try:
        stats = Worker(plan, messages, parent).run()
    except TaskqpError as exc:
        messages.put(("error", plan.worker, str(exc)))
    except Exception as exc:
        messages.put(("error", plan.worker, f"{type(exc).__name__}: {exc}"))
    else:
        messages.put(("done", plan.worker, stats))


class Worker:
    """One robot process and one controller; rows of ``plan.rows`` kept cycles."""

    def __init__(self, plan: Plan, messages: Any, parent: int) -> None:
        self.plan = plan
        self.messages = messages
        self.parent = parent
        self.scenario: CollectScenario = SCENARIOS[plan.scenario]

    def run(self) -> dict[str, Any]:
        from taskqp.experiment.child import start_robot_process, stop_robot_process
        from taskqp.zenoh_config import free_loopback_port

        plan = self.plan
        port = free_loopback_port()
        self.name = f"pepper-w{plan.worker}"
        logs = plan.out / "logs"
        logs.mkdir(exist_ok=True)
        with (logs / f"robot-w{plan.worker}.log").open("wb") as log:
            robot = start_robot_process(
                port,
                plan.seed,
                *("--name", self.name, "--config", str(plan.sim_config)),
                new_session=False,  # killing the collector's process group ends its robots too
                stdout=log,
                stderr=subprocess.STDOUT,
                preexec_fn=_die_with_parent,
            )
        try:
            return self._collect(f"tcp/127.0.0.1:{port}", robot)
        finally:
            stop_robot_process(robot)

    def _controller(self, endpoint: str) -> Any:
        from taskqp.config import ControllerConfig
        from taskqp.controller import Controller
        from taskqp.yamlio import read_yaml, validate

        plan, scenario = self.plan, self.scenario
        file = str(plan.config)
        data = read_yaml(plan.config)
        data["interface"] = {
            "type": "zenoh",
            "truth": True,
            "robot": self.name,
            "endpoint": endpoint,
            "connect_timeout": 60.0,
            "timeout": 30.0,
        }
        generators = [p for p in data.get("plugins", []) if p.get("type") == "random_posture"]
        if len(generators) != 1:
            raise ConfigError(
                "the collector needs exactly one random_posture plugin", file=file, loc=("plugins",)
            )
        generator = generators[0]
        generator.update(seed=plan.seed, joints=list(plan.joints), speed=list(scenario.speed))
        if scenario.hold is not None:
            generator["hold"] = list(scenario.hold)
        config = validate(ControllerConfig, data, file=file)
        return Controller(config, file=file, log_path="")

    def _collect(self, endpoint: str, robot: subprocess.Popen[bytes]) -> dict[str, Any]:
        from taskqp.robot.module import load_robot_module
        from taskqp.sim.config import SimConfig
        from taskqp.sim.model import build_model
        from taskqp_plugins.motion.random_posture import RandomPosture
        from taskqp_plugins.observer.features import FeatureBuilder, candidate_names, measurement_offset

        plan = self.plan
        sim = SimConfig.load(plan.sim_config)
        sim_model = build_model(load_robot_module("pepper"), sim)  # the child's model: COMs, effort limits
        ctrl = self._controller(endpoint)
        robot_model = ctrl.robot
        arm = [robot_model.joint_index(j) for j in ARM_JOINTS]
        self.effort = sim_model.effort[[sim_model.joint_names.index(j) for j in robot_model.joint_names]][arm]
        self.com = {link: sim_model.model.body_ipos[b].copy() for link, b in sim_model.link_bodies.items()}
        self.pin_model = robot_model.model
        self.pin_data = robot_model.model.createData()
        ctrl.start()
        try:
            info = ctrl.interface.info
            reported = getattr(info, "latency_cycles", None)
            latency, source = (
                (int(reported), "robot info")
                if reported is not None
                else (
                    sim.latency_cycles,
                    f"simulator config {plan.sim_config.name} (the robot's info has none)",
                )
            )
            self.messages.put(("latency", plan.worker, (latency, source)))
            offset = measurement_offset(latency)
            generator = next(p for p in ctrl.plugins if isinstance(p, RandomPosture))
            names = candidate_names(
                ARM_JOINTS,
                (
                    "qdot_d",
                    "qddot_d",
                    "tau_d",
                    "tau_d_lag4",
                    "tau_sign_mean",
                    "t_since_tau_flip",
                    "tau_impulse",
                    "travel_since_reversal",
                    "move_since_reversal",
                    "tau_d_ema",
                    "eps_lag",
                ),
            )
            live = (
                FeatureBuilder(names, ARM_JOINTS, ctrl.dt, measurement_offset=offset)
                if plan.with_features
                else None
            )
            pusher = (
                _Pusher(self.scenario, plan.seed, ctrl.dt, endpoint, self.name)
                if self.scenario.pushes
                else None
            )
            try:
                return self._loop(ctrl, arm, offset, generator, live, names, pusher, robot)
            finally:
                if pusher is not None:
                    pusher.close()
        finally:
            ctrl.stop()

    def _loop(
        self,
        ctrl: Any,
        arm: list[int],
        offset: int,
        generator: Any,
        live: Any,
        names: list[str],
        pusher: _Pusher | None,
        robot: subprocess.Popen[bytes],
    ) -> dict[str, Any]:
        plan, drop = self.plan, self.scenario.drop_contact
        n = len(ARM_JOINTS)
        cols = dataset.columns(ARM_JOINTS) + ([f"feature.{x}" for x in names] if live is not None else [])
        shard = _ShardBuffer(cols)
        pending: deque[dict[str, Any]] = deque()
        episode = plan.worker * dataset.EPISODES_PER_WORKER
        last_seq: int | None = None
        stats: dict[str, Any] = {
            "cycles": 0,
            "rows": 0,
            "dropped_contact": 0,
            "dropped_no_truth": 0,
            "contact_rows": 0,
            "saturated": dict.fromkeys(ARM_JOINTS, 0),
            "pushes": 0,
        }
        shard_dropped = 0
        index = 0
        started = time.perf_counter()
        progress, reported = 0, 0
        while stats["rows"] < plan.rows:
            if robot.poll() is not None:
                raise TaskqpError(f"the robot process exited with code {robot.returncode}")
            ctrl.step()
            stats["cycles"] += 1
            sensors = ctrl.sensors
            seq = int(sensors.seq)
            if last_seq is not None and seq != last_seq + 1:  # not contiguous: a new episode
                pending.clear()
                episode += 1
                if live is not None:
                    live.reset()
            last_seq = seq
            truth = ctrl.interface.truth
            if truth is not None and truth.seq != seq:
                truth = None
            rec: dict[str, Any] = {
                "k": seq,
                "t": float(sensors.stamp),
                "q_d": ctrl.q_d[arm].copy(),
                "qdot_d": ctrl.qdot_d[arm].copy(),
                "qddot_d": ctrl.qddot_d[arm].copy(),
                "tau_d": ctrl.tau_d[arm].copy(),
                "enc": sensors.q[arm].copy(),
                "truth": self._truth_values(truth, arm),
                "push": pusher.active if pusher is not None else None,
            }
            if live is not None:
                rec["features"] = live.push(
                    rec["q_d"], rec["qdot_d"], rec["qddot_d"], rec["tau_d"], rec["enc"]
                )
            if pusher is not None:
                pusher.step(generator, ctrl.time, seq, float(sensors.stamp))
            pending.append(rec)
            if len(pending) <= offset:
                continue
            row = pending.popleft()
            window = list(pending)  # cycles k+1 .. k+offset: the physics that shaped the reading
            answer = window[-1]
            truths = [w["truth"] for w in window]
            if any(t is None for t in truths):
                stats["dropped_no_truth"] += 1
                episode += 1
                continue
            contact = any(t["contact"] for t in truths)
            self_contact = any(t["self_contact"] for t in truths)
            if drop and (contact or self_contact):
                stats["dropped_contact"] += 1
                shard_dropped += 1
                episode += 1  # the rows around a gap are not contiguous
                continue
            stats["contact_rows"] += contact or self_contact
            saturated = np.any([t["saturated"] for t in truths], axis=0)
            for j, flag in zip(ARM_JOINTS, saturated, strict=True):
                stats["saturated"][j] += int(flag)
            t_ans = answer["truth"]
            push_id, push_link, push_force = -1, "", 0.0
            if t_ans["external"] and answer["push"] is not None:
                push_id, push_link = answer["push"]
                push_force = float(np.linalg.norm(t_ans["external"].get(push_link, np.zeros(6))[:3]))
            values = {
                "episode": episode,
                "k": row["k"],
                "t": row["t"],
                "q_d": row["q_d"],
                "qdot_d": row["qdot_d"],
                "qddot_d": row["qddot_d"],
                "tau_d": row["tau_d"],
                "q": answer["enc"],
                "eps": row["q_d"] - answer["enc"],
                "tau_ext": t_ans["tau_ext"],
                "tau_act": t_ans["tau_act"],
                "saturated": saturated,
                "q_true": t_ans["q_true"],
                "qdot_true": t_ans["qdot_true"],
                "contact": contact,
                "self_contact": self_contact,
                "push_id": push_id,
                "push_force": push_force,
                "push_link": push_link,
            }
            if live is not None:
                values["features"] = row["features"]
            shard.add(values, n)
            stats["rows"] += 1
            if shard.rows >= plan.shard_rows or stats["rows"] >= plan.rows:
                self._flush(shard, index, shard_dropped)
                index += 1
                shard_dropped = 0
                shard = _ShardBuffer(cols)
                if os.getppid() != self.parent:
                    raise TaskqpError("the collector exited")
            if stats["cycles"] - reported >= 250:
                self.messages.put(("progress", plan.worker, stats["rows"] - progress))
                progress, reported = stats["rows"], stats["cycles"]
        if shard.rows:
            self._flush(shard, index, shard_dropped)
        self.messages.put(("progress", plan.worker, stats["rows"] - progress))
        stats["wall_s"] = time.perf_counter() - started
        stats["cycles_per_s"] = stats["cycles"] / stats["wall_s"]
        stats["unclear"] = int(generator.unclear)
        stats["retargets"] = int(generator.retargets)
        stats["setpoints"] = int(generator.changes)
        stats["pushes"] = pusher.count if pusher is not None else 0
        stats["push_log"] = pusher.log if pusher is not None else []
        return stats

    def _flush(self, shard: _ShardBuffer, index: int, dropped: int) -> None:
        name = f"shard-w{self.plan.worker:02d}-{index:05d}.parquet"
        rows = dataset.write_shard(self.plan.out, name, shard.data(), shard.columns)
        self.messages.put(
            (
                "shard",
                self.plan.worker,
                {
                    "file": name,
                    "rows": rows,
                    "seed": self.plan.seed,
                    "worker": self.plan.worker,
                    "index": index,
                    "dropped_contact": dropped,
                },
            )
        )

    def _truth_values(self, truth: Any, arm: list[int]) -> dict[str, Any] | None:
        """What the rows need from one cycle's ground truth (None: no truth for this cycle)."""
        if truth is None:
            return None
        forces = [f for f in truth.contacts.values() if np.linalg.norm(f) > _CONTACT_TOL]
        net = float(np.linalg.norm(np.sum(forces, axis=0))) if forces else 0.0
        total = float(sum(np.linalg.norm(f) for f in forces))
        external = {k: v for k, v in truth.external.items() if np.linalg.norm(v[:3]) > _CONTACT_TOL}
        tau = truth.tau[arm]
        return {
            # Self contacts cancel in the sum over the robot's links; contacts with the scene do not.
            "self_contact": total - net > _CONTACT_TOL,
            "contact": net > _CONTACT_TOL or bool(external),
            "external": external,
            "tau_ext": self._tau_ext(truth.q, external)[arm],
            "tau_act": tau,
            "saturated": np.abs(tau) >= self.effort * (1 - 1e-9),
            "q_true": truth.q[arm],
            "qdot_true": truth.qdot[arm],
        }

    def _tau_ext(self, q: np.ndarray, external: dict[str, np.ndarray]) -> np.ndarray:
        return external_joint_torque(self.pin_model, self.pin_data, q, external, self.com)


class _ShardBuffer:
    """Rows of one shard, column by column."""

    def __init__(self, columns: list[str]) -> None:
        self.columns = columns
        self._lists: dict[str, list[Any]] = {c: [] for c in columns}
        self.rows = 0

    def add(self, values: dict[str, Any], n: int) -> None:
        lists = self._lists
        for key, value in values.items():
            if key == "features":
                for name, x in zip((c for c in self.columns if c.startswith("feature.")), value, strict=True):
                    lists[name].append(float(x))
            elif isinstance(value, np.ndarray) and value.shape == (n,):
                for joint, x in zip(ARM_JOINTS, value, strict=True):
                    lists[f"{key}.{joint}"].append(x)
            else:
                lists[key].append(value)
        self.rows += 1

    def data(self) -> dict[str, Any]:
        return self._lists


class _Pusher:
    """Pushes of the touch scenario, sent over Zenoh as ``taskqp touch`` sends them."""

    def __init__(self, scenario: CollectScenario, seed: int, dt: float, endpoint: str, robot: str) -> None:
        import zenoh

        from taskqp import protocol as p
        from taskqp.zenoh_config import open_session

        assert scenario.pushes is not None
        self.plan = scenario.pushes
        self.rng = np.random.default_rng(seed + 7)
        self.dt = dt
        self.p = p
        self.session = open_session("controller", None, endpoint=endpoint)
        self.publisher = self.session.declare_publisher(
            p.Keys(robot).touch, express=True, congestion_control=zenoh.CongestionControl.BLOCK
        )
        self.active: tuple[int, str] | None = None  # (push id, link) of the push last sent
        self._busy_until = 1.0  # s: no push before, nor during a push and its gap
        self.count = 0
        self.log: list[dict[str, Any]] = []  # every push sent (the manifest's "pushes")
        self._draw()

    def _draw(self) -> None:
        """The next push: kind, force, link, direction."""
        plan, rng = self.plan, self.rng
        self._ramp, self._hold = plan.slow if rng.random() < plan.slow_share else plan.step
        self._still = bool(rng.random() < plan.still_share)
        direction = rng.normal(size=3)
        self._force = float(rng.choice(plan.forces)) * direction / np.linalg.norm(direction)
        self._link, self._point = plan.sites[int(rng.integers(len(plan.sites)))]

    def step(self, generator: Any, now: float, seq: int, stamp: float) -> None:
        """Send the next push when its moment has come: during a pause long enough for it, with the
        arm settled (still), or while the arm moves. ``seq``, ``stamp``: the state just read, which the
        touch answers (the protocol's acceptance rule)."""
        if now < self._busy_until:
            return
        duration = 2 * self._ramp + self._hold
        pause_left = generator.pause_left(now)
        if self._still:
            if pause_left is None or pause_left < duration + 0.1 or generator.paused_for(now) < 0.3:
                return
        elif pause_left is not None:
            return
        msg = self.p.TouchMsg(self._link, np.array(self._point), self._force, duration, self._ramp)
        self.publisher.put(self.p.encode_touch(msg, seq, stamp))
        self.active = (self.count, self._link)
        self.log.append(
            {
                "push_id": self.count,
                "link": self._link,
                "point": list(self._point),
                "force": self._force.tolist(),
                "level": float(np.linalg.norm(self._force)),
                "ramp": self._ramp,
                "hold": self._hold,
                "duration": duration,
                "still": self._still,
                "sent_at": now,
            }
        )
        self.count += 1
        self._busy_until = now + duration + self.plan.gap
        self._draw()

    def close(self) -> None:
        self.session.close()
