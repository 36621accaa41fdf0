"""The robot model: pinocchio model of the controlled joints, limits, and coal collision geometry.

Built once from a :class:`RobotModule`; holds no per-step state (that is :class:`RobotState`).
Only fixed-base robots whose controlled joints are 1-DoF (revolute, prismatic) are supported, so
q, q̇ and q̈ all have ``nv`` entries. Their order is the URDF's order of the controlled joints
(pinocchio's), whatever order the module lists them in: one order everywhere, no permutations.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from functools import cached_property
from itertools import combinations

import coal
import numpy as np
import pinocchio as pin

from taskqp.errors import ConfigError
from taskqp.robot.module import RobotModule, load_robot_module


@dataclass(frozen=True)
class Limits:
    """Per controlled joint, in ``RobotModel.joint_names`` order. Units rad, rad/s, rad/s², N·m."""

    lower: np.ndarray
    upper: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    effort: np.ndarray


@dataclass(frozen=True)
class CollisionPairSpec:
    """One self-collision pair, resolved to pinocchio geometry indices."""

    body1: str
    body2: str
    geometry_pair_index: int  # index in geometry_model.collisionPairs
    interaction_distance: float | None
    safety_distance: float | None


class RobotModel:
    """Static model: pinocchio ``Model``, limits, frames, collision geometry of a robot module."""

    def __init__(self, module: RobotModule) -> None:
        self.module = module
        self._where = module.source_name
        urdf = module.urdf_path
        full = pin.buildModelFromUrdf(str(urdf))
        self._full = full
        names = [full.names[i] for i in range(1, full.njoints)]
        controlled = names if module.joints == "all" else list(module.joints)
        for i, joint in enumerate(controlled):
            if joint not in names:
                raise ConfigError(
                    f"unknown joint {joint!r} (URDF {urdf.name} has: {names})",
                    file=self._where,
                    loc=("joints", i),
                )
            if full.joints[full.getJointId(joint)].nq != 1:
                raise ConfigError(
                    f"joint {joint!r} is not 1-DoF; only revolute and prismatic joints can be controlled",
                    file=self._where,
                    loc=("joints", i),
                )
        for joint in module.default_posture:
            if joint not in names:
                raise ConfigError(
                    f"unknown joint {joint!r}", file=self._where, loc=("default_posture", joint)
                )
        for joint in module.limits:  # limits of locked joints are allowed and unused
            if joint not in names:
                raise ConfigError(f"unknown joint {joint!r}", file=self._where, loc=("limits", joint))

        q_full = self._full_default_posture()
        locked = [full.getJointId(n) for n in names if n not in controlled]
        self.model: pin.Model = pin.buildReducedModel(full, locked, q_full) if locked else full
        self.joint_names: list[str] = [self.model.names[i] for i in range(1, self.model.njoints)]
        if self.model.nq != len(controlled) or self.model.nv != len(controlled):
            raise ConfigError(
                "controlled joints must be 1-DoF joints of a fixed-base robot",
                file=self._where,
                loc=("joints",),
            )
        self.nv: int = self.model.nv
        self._urdf = urdf
        self.limits = self._limits()
        self.default_q = self._module_default_q()
        for i, frame in enumerate(module.frames):
            self.frame_id(frame, loc=("frames", i))

    # -- names ---------------------------------------------------------------------------------
    def joint_index(self, name: str, *, file: str | None = None, loc: tuple[str | int, ...] = ()) -> int:
        try:
            return self.joint_names.index(name)
        except ValueError:
            raise ConfigError(
                f"unknown joint {name!r} (controlled joints: {self.joint_names})", file=file, loc=loc
            ) from None

    def frame_id(self, name: str, *, file: str | None = None, loc: tuple[str | int, ...] = ()) -> int:
        if not self.model.existFrame(name):
            known = sorted({f.name for f in self.model.frames})
            raise ConfigError(
                f"unknown frame {name!r} (robot {self.module.name} has: {known})",
                file=file or (self._where if loc and loc[0] == "frames" else None),
                loc=loc,
            )
        return int(self.model.getFrameId(name))

    # -- limits --------------------------------------------------------------------------------
    def _full_default_posture(self) -> np.ndarray:
        full = self._full
        q = pin.neutral(full)
        for name, value in self.module.default_posture.items():
            q[full.joints[full.getJointId(name)].idx_q] = value
        return np.clip(q, full.lowerPositionLimit, full.upperPositionLimit)

    def _limits(self) -> Limits:
        m = self.model
        lower = m.lowerPositionLimit.copy()
        upper = m.upperPositionLimit.copy()
        velocity = m.velocityLimit.copy()
        effort = m.effortLimit.copy()
        acceleration = np.full(self.nv, self.module.default_acceleration_limit)
        for name, override in self.module.limits.items():
            if name not in self.joint_names:
                continue
            i = self.joint_names.index(name)
            for key, array in (
                ("lower", lower),
                ("upper", upper),
                ("velocity", velocity),
                ("acceleration", acceleration),
                ("effort", effort),
            ):
                value = getattr(override, key)
                if value is not None:
                    array[i] = value
        for i, name in enumerate(self.joint_names):
            if not lower[i] < upper[i]:
                raise ConfigError(
                    f"joint {name!r}: lower limit {lower[i]} is not below upper {upper[i]}",
                    file=self._where,
                    loc=("limits", name),
                )
        velocity[velocity <= 0] = np.inf  # URDFs write 0 for "not given"
        effort[effort <= 0] = np.inf
        return Limits(lower, upper, velocity, acceleration, effort)

    def _module_default_q(self) -> np.ndarray:
        full_q = self._full_default_posture()
        q = np.array([full_q[self._full.joints[self._full.getJointId(n)].idx_q] for n in self.joint_names])
        return np.clip(q, self.limits.lower, self.limits.upper)

    def random_configuration(self, rng: np.random.Generator, margin: float = 0.0) -> np.ndarray:
        """Uniform within limits shrunk by ``margin`` × range on each side."""
        span = self.limits.upper - self.limits.lower
        return rng.uniform(self.limits.lower + margin * span, self.limits.upper - margin * span)

    # -- collision geometry --------------------------------------------------------------------
    @property
    def geometry_model(self) -> pin.GeometryModel:
        """Collision geometry of the controlled robot, with the module's self-collision pairs."""
        return self._collision[0]

    @property
    def collision_pairs(self) -> list[CollisionPairSpec]:
        """The module's self-collision pairs, one per pair of geometries."""
        return self._collision[1]

    @cached_property
    def _collision(self) -> tuple[pin.GeometryModel, list[CollisionPairSpec]]:
        """Collision geometry from the URDF ``<collision>`` elements; meshes become convex hulls.

        Built on first use (meshes take time to load) with the module's self-collision pairs.
        """
        full_geom = pin.buildGeomFromUrdf(
            self._full,
            str(self._urdf),
            pin.GeometryType.COLLISION,
            package_dirs=[str(p) for p in self.module.package_paths],
        )
        locked = [
            self._full.getJointId(n)
            for n in (self._full.names[i] for i in range(1, self._full.njoints))
            if n not in self.joint_names
        ]
        if locked:
            _, geom = pin.buildReducedModel(self._full, full_geom, locked, self._full_default_posture())
        else:
            geom = full_geom
        for obj in geom.geometryObjects:
            if isinstance(obj.geometry, coal.BVHModelBase):  # hull-vs-hull ~2 µs, mesh-vs-mesh ~70 µs
                obj.geometry = convex_hull(obj.geometry)
            obj.geometry.computeLocalAABB()  # GJK's first guess (see geometry_data)
        return geom, self._add_collision_pairs(geom)

    def geometry_data(self) -> pin.GeometryData:
        """Placements and distance queries for :attr:`geometry_model`, carrying no state between calls.

        pinocchio's requests start GJK from the previous call's result, so the distance of one
        configuration depended on the path to it (by µm on hulls, by tens of mm on non-convex
        point sets); starting from the shapes' bounding boxes gives every call the same answer.
        """
        data = pin.GeometryData(self.geometry_model)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", DeprecationWarning)  # the flag is deprecated, still read
            for request in data.distanceRequests:
                request.enable_cached_gjk_guess = False
                request.gjk_initial_guess = coal.GJKInitialGuess.BoundingVolumeGuess
        return data

    def link_of_geometry(self, geom: pin.GeometryModel, index: int) -> str:
        return str(self.model.frames[geom.geometryObjects[index].parentFrame].name)

    def _geometries_by_link(self, geom: pin.GeometryModel) -> dict[str, list[int]]:
        by_link: dict[str, list[int]] = {}
        for i in range(len(geom.geometryObjects)):
            by_link.setdefault(self.link_of_geometry(geom, i), []).append(i)
        return by_link

    def _add_collision_pairs(self, geom: pin.GeometryModel) -> list[CollisionPairSpec]:
        spec = self.module.self_collision
        by_link = self._geometries_by_link(geom)
        pairs: list[tuple[str, str, float | None, float | None]] = []
        if spec.mode == "pairs":
            for i, pair in enumerate(spec.pairs):
                for key in ("body1", "body2"):
                    link = getattr(pair, key)
                    if link not in by_link:
                        raise ConfigError(
                            f"link {link!r} has no collision geometry (links with geometry: "
                            f"{sorted(by_link)})",
                            file=self._where,
                            loc=("self_collision", "pairs", i, key),
                        )
                pairs.append((pair.body1, pair.body2, pair.interaction_distance, pair.safety_distance))
        else:
            excluded = {frozenset(p) for p in spec.exclude}
            if spec.srdf is not None:
                excluded |= _srdf_disabled_pairs(self.module.resolve_path(spec.srdf, "self_collision.srdf"))
            for a, b in combinations(sorted(by_link), 2):
                if frozenset((a, b)) not in excluded and not self._adjacent(a, b):
                    pairs.append((a, b, None, None))
        specs: list[CollisionPairSpec] = []
        for a, b, di, ds in pairs:
            for ga in by_link[a]:
                for gb in by_link[b]:
                    geom.addCollisionPair(pin.CollisionPair(ga, gb))
                    specs.append(CollisionPairSpec(a, b, len(geom.collisionPairs) - 1, di, ds))
        return specs

    def _adjacent(self, link_a: str, link_b: str) -> bool:
        """Links on the same joint, or on a joint and its parent joint, count as adjacent."""
        ja = self.model.frames[self.model.getFrameId(link_a)].parentJoint
        jb = self.model.frames[self.model.getFrameId(link_b)].parentJoint
        return ja == jb or self.model.parents[ja] == jb or self.model.parents[jb] == ja


def convex_hull(mesh: coal.BVHModelBase) -> coal.ConvexBase:
    """The mesh's convex hull (qhull, through coal), triangulated: its faces give GJK's support search
    the neighbour graph it climbs, which is only right on a convex set."""
    mesh.buildConvexHull(True, "Qt")
    return mesh.convex


def _srdf_disabled_pairs(path: object) -> set[frozenset[str]]:
    import xml.etree.ElementTree as ET

    root = ET.parse(str(path)).getroot()
    return {frozenset((e.get("link1", ""), e.get("link2", ""))) for e in root.iter("disable_collisions")}


def load_robot(name_or_path: str) -> RobotModel:
    """A :class:`RobotModel` by registered name or module YAML path."""
    return RobotModel(load_robot_module(name_or_path))
