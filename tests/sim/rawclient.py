"""A controller written from docs/protocol.md alone: raw bytes on Zenoh, for the hostile-input tests."""

from __future__ import annotations

import struct
import time
from typing import Any

import numpy as np
import zenoh

from taskqp import protocol as p
from taskqp.interfaces.zenoh import query_info
from taskqp.robot.model import load_robot
from taskqp.zenoh_config import open_session

KEYS = p.Keys("pepper")
JOINTS = load_robot("pepper").joint_names
LAYOUT = p.JointLayout(JOINTS)


def command_bytes(
    seq: int, stamp: float, q: np.ndarray, *, flags: int = 0, reserved: int = 0, version: int | None = None
) -> bytes:
    """A command answering state ``seq``; the header fields are written as given, even out of range."""
    zeros = np.zeros(len(q))
    data = bytearray(p.encode_command(LAYOUT, p.CommandMsg(0, q, zeros, zeros, 0.0)))
    struct.pack_into("<Qd", data, 16, seq, stamp)
    data[7] = flags
    struct.pack_into("<H", data, 10, reserved)
    if version is not None:
        struct.pack_into("<H", data, 4, version)
    return bytes(data)


class RawClient:
    """Subscribes to the states (in arrival order) and puts whatever bytes it is given on ``command``."""

    def __init__(self, endpoint: str, *, token: bool = True, config: str | None = None) -> None:
        self.session = open_session("controller", config, endpoint=endpoint)
        self._states = self.session.declare_subscriber(KEYS.state, zenoh.handlers.FifoChannel(4096))
        info = query_info(self.session, KEYS, 120.0)  # a robot process starting on a loaded machine
        assert info is not None, "the robot process did not answer info"
        self.info = info
        self.publisher = self.session.declare_publisher(
            KEYS.command, express=True, congestion_control=zenoh.CongestionControl.BLOCK
        )
        self._token: Any = self.session.liveliness().declare_token(KEYS.alive_controller) if token else None
        self.last = self.state()

    def state(self, after: int = -2, timeout: float = 20.0) -> p.StateMsg:
        """The next state received (a republished one counts) whose seq is greater than ``after``."""
        deadline = time.monotonic() + timeout
        while True:
            sample = self._states.try_recv()
            if sample is None:
                assert time.monotonic() < deadline, f"no state after {after} within {timeout} s"
                time.sleep(0.0005)
                continue
            msg = p.decode_state(LAYOUT, sample.payload.to_bytes())
            if msg.seq > after:
                self.last = msg
                return msg

    def latest(self, after: int = -2, timeout: float = 20.0) -> p.StateMsg:
        """The newest state received so far, waiting for one whose seq is greater than ``after``."""
        state = self.state(after, timeout)
        while (sample := self._states.try_recv()) is not None:
            msg = p.decode_state(LAYOUT, sample.payload.to_bytes())
            if msg.seq >= state.seq:
                state = msg
        self.last = state
        return state

    def touch_publisher(self) -> zenoh.Publisher:
        """A publisher on ``touch`` that blocks rather than drops (a loaded machine drops otherwise)."""
        return self.session.declare_publisher(KEYS.touch, congestion_control=zenoh.CongestionControl.BLOCK)

    def put(self, data: bytes) -> None:
        self.publisher.put(data)

    def answer(self, state: p.StateMsg, q: np.ndarray) -> None:
        self.put(command_bytes(state.seq, state.stamp, q))

    def close(self) -> None:
        self.session.close()
