"""The simulated robot's configuration (``etc/sim/<robot>.yaml``), validated by pydantic.

Every value has a default here equal to the one written, with its reason, in ``etc/sim/pepper.yaml``;
the YAML stays the place where a reader sees the resolved numbers.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

from taskqp.errors import ConfigError
from taskqp.yamlio import read_yaml, validate

Positive = Annotated[float, Field(gt=0)]
NonNegative = Annotated[float, Field(ge=0)]
Vec3 = tuple[float, float, float]


class Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class Actuator(Strict):
    """One joint's motor-side model; units N·m, rad, s, kg·m²."""

    kp: Positive  # N·m/rad, motor-board position gain
    kd: NonNegative  # N·m·s/rad, on the velocity error (reference rate − motor velocity)
    armature: Positive  # kg·m², rotor inertia reflected through the gear
    coulomb: NonNegative  # N·m, dry friction on the motor side
    viscous: NonNegative  # N·m·s/rad, viscous friction on the motor side
    backlash: NonNegative  # rad, half-width b of the gear gap: link − motor ∈ [−b, b]
    stiffness: Annotated[float, Field(gt=0, le=1)]  # NAOqi "stiffness": fraction of the URDF effort limit


class ActuatorOverride(Strict):
    """Per-joint replacement of some fields of the default actuator."""

    kp: Positive | None = None
    kd: NonNegative | None = None
    armature: Positive | None = None
    coulomb: NonNegative | None = None
    viscous: NonNegative | None = None
    backlash: NonNegative | None = None
    stiffness: Annotated[float, Field(gt=0, le=1)] | None = None


class Actuators(Strict):
    default: Actuator
    joints: dict[str, ActuatorOverride] = {}

    def for_joint(self, name: str) -> Actuator:
        """The default updated with the joint's override."""
        override = self.joints.get(name)
        if override is None:
            return self.default
        return self.default.model_copy(update=override.model_dump(exclude_none=True))


class Encoder(Strict):
    bits: Annotated[int, Field(ge=1, le=32)] = 12  # counts per turn = 2**bits
    noise_std: NonNegative = 3e-4  # rad, Gaussian, added before quantization

    @property
    def resolution(self) -> float:
        """rad per count."""
        return 2 * math.pi / 2**self.bits


class Constraints(Strict):
    """MuJoCo solver parameters of the friction, gap and stop constraints (``solref`` = time constant s,
    damping ratio; ``solimp`` = dmin, dmax, width m, midpoint, power)."""

    friction_solref: tuple[Positive, Positive] = (0.002, 1.0)
    friction_solimp: tuple[float, float, float, float, float] = (0.99, 0.999, 0.001, 0.5, 2.0)
    backlash_solref: tuple[Positive, Positive] = (0.002, 1.0)
    stop_solref: tuple[Positive, Positive] = (0.004, 1.0)
    stop_margin: NonNegative = 0.02  # rad, the hard stop sits this far past each URDF joint limit


class Obstacle(Strict):
    """A static scene geometry the robot can touch (MuJoCo sizes: box half-extents; capsule radius and
    half-length along its local z; sphere radius)."""

    name: str
    shape: Literal["box", "capsule", "sphere"]
    pos: Vec3  # m, world
    rpy: Vec3 = (0.0, 0.0, 0.0)  # rad, URDF convention (fixed-axis roll, pitch, yaw)
    size: list[Positive]
    rgba: tuple[float, float, float, float] = (0.8, 0.6, 0.5, 1.0)

    @model_validator(mode="after")
    def _size_matches_shape(self) -> Obstacle:
        expected = {"box": 3, "capsule": 2, "sphere": 1}[self.shape]
        if len(self.size) != expected:
            raise ValueError(f"a {self.shape} takes {expected} size values, got {len(self.size)}")
        return self


class SimConfig(Strict):
    control_dt: Positive = 0.012  # s
    physics_dt: Positive = 0.001  # s
    latency_cycles: Annotated[int, Field(ge=0)] = 1
    watchdog_cycles: Annotated[int, Field(ge=1)] = 25
    settle_time: NonNegative = 0.5  # s of physics run by reset() with the reference held
    floor: bool = True
    encoder: Encoder = Encoder()
    actuators: Actuators
    constraints: Constraints = Constraints()
    obstacles: list[Obstacle] = []

    # Set by the loader: the file the config came from, for error messages.
    source: Path | None = Field(default=None, exclude=True)

    @model_validator(mode="after")
    def _dt_divides(self) -> SimConfig:
        n = round(self.control_dt / self.physics_dt)
        if n < 1 or abs(n * self.physics_dt - self.control_dt) > 1e-9:
            raise ValueError("control_dt must be a whole multiple of physics_dt")
        names = [o.name for o in self.obstacles]
        if len(set(names)) != len(names):
            raise ValueError(f"duplicate obstacle names: {sorted({n for n in names if names.count(n) > 1})}")
        return self

    @property
    def substeps(self) -> int:
        """Physics steps per control cycle."""
        return round(self.control_dt / self.physics_dt)

    @property
    def source_name(self) -> str | None:
        return str(self.source) if self.source is not None else None

    def check_joints(self, joint_names: list[str]) -> None:
        """Overrides must name controlled joints: a typo would otherwise silently keep the default."""
        for name in self.actuators.joints:
            if name not in joint_names:
                raise ConfigError(
                    f"not a controlled joint (controlled: {', '.join(joint_names)})",
                    file=self.source_name,
                    loc=("actuators", "joints", name),
                )

    @classmethod
    def load(cls, path: str | Path) -> SimConfig:
        data = read_yaml(path)
        config = validate(cls, data, file=str(path))
        return config.model_copy(update={"source": Path(path).resolve()})
