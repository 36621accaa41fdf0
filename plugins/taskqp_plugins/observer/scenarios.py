"""What ``taskqp observer collect --scenario NAME`` records: training data and the evaluation sets.

* ``train`` — free motion for training (the default, 45 min of robot time as in the paper);
* ``free`` — free motion like training, on seeds training never used;
* ``fast`` — free motion faster than any in training (peak joint speeds above training's maximum);
* ``touch`` — pushes of 2–20 N, step-like (20 ms ramp) and slow ramps (1 s), at the hand, forearm and
  upper arm, in random 3-D directions, on a still arm (during a pause at a set-point) and on a moving
  one, with push-free time between them for chance levels.

Free-motion scenarios drop every row that touched anything (truth) and count them; ``touch`` keeps
every row and labels it (``push_id``, ``push_force``, ``push_link``, ``contact``, ``self_contact``).
"""

from __future__ import annotations

from dataclasses import dataclass

TRAIN_SPEED = (0.5, 3.0)  # rad/s, peak joint speed of a motion (the shipped free-motion config)


@dataclass(frozen=True)
class PushPlan:
    forces: tuple[float, ...] = (2.0, 3.0, 5.0, 10.0, 15.0, 20.0)  # N
    # (link, point in the link frame, m): hand; mid-forearm and 60 % of the upper arm, on the link's axis
    # (the frame origins sit on joint axes, where a force makes no torque on the joints they carry)
    sites: tuple[tuple[str, tuple[float, float, float]], ...] = (
        ("l_gripper", (0.0, 0.0, 0.0)),
        ("LForeArm", (0.08, 0.0, 0.0)),
        ("LBicep", (0.11, 0.015, 0.0)),
    )
    step: tuple[float, float] = (0.02, 0.3)  # s: ramp, hold at full force
    slow: tuple[float, float] = (1.0, 0.3)  # s: ramp, hold
    slow_share: float = 0.3  # share of pushes that are slow ramps
    still_share: float = 0.5  # share of pushes started during a pause (still arm)
    gap: float = 1.0  # s of push-free motion after each push


@dataclass(frozen=True)
class CollectScenario:
    name: str
    description: str
    default_duration: float  # s of robot time
    seed_offset: int  # added to --seed: evaluation never reuses a training seed
    speed: tuple[float, float] = TRAIN_SPEED  # rad/s
    hold: tuple[float, float] | None = None  # s of pause at set-points; None: the config's
    pushes: PushPlan | None = None
    drop_contact: bool = True


SCENARIOS = {
    s.name: s
    for s in (
        CollectScenario("train", "free motion for training", 45 * 60.0, 0),
        CollectScenario("free", "unseen free motion (new seeds)", 10 * 60.0, 10_000),
        CollectScenario(
            "fast", "free motion faster than any in training", 10 * 60.0, 20_000, speed=(3.0, 4.0)
        ),
        CollectScenario(
            "touch",
            "pushes of 2-20 N on hand, forearm and upper arm, on a still and a moving arm",
            30 * 60.0,
            30_000,
            hold=(2.5, 4.0),
            pushes=PushPlan(),
            drop_contact=False,
        ),
    )
}
