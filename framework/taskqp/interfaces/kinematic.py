"""``kinematic``: an in-process perfect robot (q = q_d), for tests and quick runs."""

from __future__ import annotations

import numpy as np

from taskqp.interfaces.base import Command, RobotInterface, Sensors


class KinematicInterface(RobotInterface):
    """Reports exactly the last commanded position; its clock is the controller's."""

    def start(self, initial_q: np.ndarray) -> Sensors:
        self._q = np.array(initial_q, dtype=float)
        self._seq = 0
        return self.read()

    def read(self) -> Sensors:
        return Sensors(q=self._q.copy(), seq=self._seq, stamp=self._seq * self.timestep)

    def write(self, command: Command) -> None:
        self._q[:] = command.q
        self._seq += 1
