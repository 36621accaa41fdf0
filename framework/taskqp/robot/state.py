"""Per-step robot state: kinematics of the controller's (desired) configuration, computed once.

Tasks and constraints read frames, Jacobians and drift accelerations from here; the expensive
quantities (centre of mass, mass matrix) are computed only when someone asks, once per update.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from taskqp.robot.model import RobotModel

LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
LOCAL = pin.ReferenceFrame.LOCAL


class RobotState:
    """q (rad), q̇ (rad/s) and everything pinocchio derives from them at zero acceleration."""

    def __init__(self, robot: RobotModel) -> None:
        self.robot = robot
        self.model = robot.model
        self.data = robot.model.createData()
        self.q = robot.default_q.copy()
        self.v = np.zeros(robot.nv)
        self._zero = np.zeros(robot.nv)
        self._com_valid = False
        self._mass_valid = False
        self._geometry_valid = False
        self._geometry_data: pin.GeometryData | None = None
        # Each frame's placement as a live reference into data.oMf (its storage never moves), kept:
        # indexing the vector makes a new wrapper, ~0.5 µs a call.
        self._placements: dict[int, pin.SE3] = {}
        self.update(self.q, self.v)

    def update(self, q: np.ndarray, v: np.ndarray) -> None:
        """Forward kinematics at (q, v, q̈ = 0): placements, joint Jacobians, drift accelerations."""
        self.q[:] = q
        self.v[:] = v
        pin.forwardKinematics(self.model, self.data, self.q, self.v, self._zero)
        pin.computeJointJacobians(self.model, self.data)
        pin.updateFramePlacements(self.model, self.data)
        self._com_valid = self._mass_valid = self._geometry_valid = False

    # -- frames --------------------------------------------------------------------------------
    def frame_placement(self, frame_id: int) -> pin.SE3:
        """World placement of the frame at the last update (a live reference: copy it to keep it)."""
        placement = self._placements.get(frame_id)
        if placement is None:
            placement = self._placements[frame_id] = self.data.oMf[frame_id]
        return placement

    def frame_jacobian(self, frame_id: int, reference: pin.ReferenceFrame = LWA) -> np.ndarray:
        """6×nv, linear rows first."""
        return pin.getFrameJacobian(self.model, self.data, frame_id, reference)

    def frame_drift(self, frame_id: int, reference: pin.ReferenceFrame = LWA) -> np.ndarray:
        """J̇q̇ of the frame, the acceleration at q̈ = 0: shape (6,), linear part first (m/s²), then
        angular (rad/s²). In ``LWA`` the linear part is the classical acceleration of the frame origin
        and both parts are in world axes; in ``LOCAL`` it is pinocchio's spatial acceleration in the
        frame's axes. Same order and reference as :meth:`frame_jacobian`'s rows."""
        if reference == LWA:
            return pin.getFrameClassicalAcceleration(self.model, self.data, frame_id, LWA).vector
        return pin.getFrameAcceleration(self.model, self.data, frame_id, reference).vector

    def joint_jacobian(self, joint_id: int) -> np.ndarray:
        """6×nv in LOCAL_WORLD_ALIGNED at the joint origin."""
        return pin.getJointJacobian(self.model, self.data, joint_id, LWA)

    # -- lazily computed -----------------------------------------------------------------------
    def com(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Centre of mass (m), its Jacobian (3×nv) and drift acceleration (m/s²)."""
        if not self._com_valid:
            pin.centerOfMass(self.model, self.data, self.q, self.v, self._zero)
            pin.jacobianCenterOfMass(self.model, self.data, self.q)
            self._com_valid = True
        return self.data.com[0], self.data.Jcom, self.data.acom[0]

    def mass_matrix(self) -> np.ndarray:
        """M(q), symmetric, nv×nv."""
        if not self._mass_valid:
            pin.crba(self.model, self.data, self.q)
            self.data.M = np.triu(self.data.M) + np.triu(self.data.M, 1).T
            self._mass_valid = True
        return self.data.M

    def nonlinear_effects(self) -> np.ndarray:
        """h(q, q̇) = C q̇ + g (N·m)."""
        return pin.nonLinearEffects(self.model, self.data, self.q, self.v)

    def geometry(self) -> tuple[pin.GeometryModel, pin.GeometryData]:
        """Collision geometry placed at the current q."""
        geom = self.robot.geometry_model
        if self._geometry_data is None:
            self._geometry_data = self.robot.geometry_data()
        if not self._geometry_valid:
            pin.updateGeometryPlacements(self.model, self.data, geom, self._geometry_data)
            self._geometry_valid = True
        return geom, self._geometry_data
