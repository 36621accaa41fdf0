"""A faulty link between controller and robot process: a Zenoh relay that drops, delays, duplicates
and reorders messages, and cuts gaps (runs of consecutive messages dropped), for the fault tests."""

from __future__ import annotations

import heapq
import json
import random
import threading
import time
from collections.abc import Sequence

import zenoh

from taskqp import protocol as p
from taskqp.interfaces.zenoh import query_info
from taskqp.zenoh_config import default_config, free_loopback_port
from tests.sim.rawclient import KEYS

CHANNELS = ("state", "command")


class FaultyRelay:
    """Forwards taskqp/pepper/{state,command,info} to taskqp/relayed/..., dropping, delaying,
    duplicating and reordering messages at the given rate each (per message, seeded).

    ``gaps`` cuts runs of consecutive messages of a channel: ``{"state": (period, lengths)}`` drops,
    from the ``period``-th message of that channel on, ``lengths[i % len(lengths)]`` messages at the
    start of its i-th block of ``period`` (each block begins with the gap, then flows)."""

    def __init__(
        self,
        endpoint: str,
        rate: float,
        seed: int = 0,
        gaps: dict[str, tuple[int, Sequence[int]]] | None = None,
    ) -> None:
        # Listens on its own port for the controller: peers do not route for each other.
        self.endpoint = f"tcp/127.0.0.1:{free_loopback_port()}"
        config = default_config("controller", endpoint)
        config["listen"]["endpoints"] = [self.endpoint]
        self.session = zenoh.open(zenoh.Config.from_json5(json.dumps(config)))
        self.out = p.Keys("relayed")
        self.rng = random.Random(seed)
        self.rate = rate
        self.gaps = gaps or {}
        for channel, (period, lengths) in self.gaps.items():
            assert channel in CHANNELS and all(0 < n < period for n in lengths), (channel, period, lengths)
        self.faults = dict.fromkeys(("dropped", "delayed", "duplicated", "reordered"), 0)
        self.cut: dict[str, list[int]] = {c: [] for c in CHANNELS}  # seq of every message cut by a gap
        self._seen = dict.fromkeys(CHANNELS, 0)
        self._queue: list[tuple[float, int, str, bytes]] = []
        self._held: dict[str, bytes | None] = dict.fromkeys(CHANNELS)
        self._n = 0
        self._lock = threading.Lock()
        self._stop = threading.Event()
        s = self.session
        info = query_info(s, KEYS, 120.0)  # the robot's, served as is (a get inside a callback would block)
        assert info is not None
        self.info = info
        self._info = info.to_json()
        self._entities = [
            s.declare_subscriber(KEYS.state, lambda x: self._on("state", x.payload.to_bytes())),
            s.declare_subscriber(self.out.command, lambda x: self._on("command", x.payload.to_bytes())),
            s.declare_queryable(self.out.info, self._on_info),
            s.liveliness().declare_token(self.out.alive_robot),
            s.liveliness().declare_token(KEYS.alive_controller),
        ]
        self._thread = threading.Thread(target=self._release, daemon=True)
        self._thread.start()

    def _on_info(self, query: zenoh.Query) -> None:
        query.reply(self.out.info, self._info)

    def _push(self, when: float, channel: str, data: bytes) -> None:
        self._n += 1
        heapq.heappush(self._queue, (when, self._n, channel, data))

    def _in_gap(self, channel: str) -> bool:
        n = self._seen[channel]
        self._seen[channel] = n + 1
        if channel not in self.gaps:
            return False
        period, lengths = self.gaps[channel]
        block = n // period
        return block > 0 and n % period < lengths[(block - 1) % len(lengths)]

    def _on(self, channel: str, data: bytes) -> None:
        now = time.monotonic()
        with self._lock:
            if self._in_gap(channel):
                self.cut[channel].append(p.decode_header(data).seq)
                return
            draw = self.rng.random()
            r = self.rate
            if draw < r:
                self.faults["dropped"] += 1
                return
            if draw < 2 * r:
                self.faults["delayed"] += 1
                self._push(now + self.rng.uniform(0.005, 0.06), channel, data)
                return
            if draw < 3 * r:
                self.faults["duplicated"] += 1
                self._push(now, channel, data)
                self._push(now + 0.001, channel, data)
                return
            if draw < 4 * r and self._held[channel] is None:
                self.faults["reordered"] += 1  # held back, sent right after the next one
                self._held[channel] = data
                return
            self._push(now, channel, data)
            held, self._held[channel] = self._held[channel], None
            if held is not None:
                self._push(now, channel, held)

    def _release(self) -> None:
        while not self._stop.is_set():
            with self._lock:
                due = []
                while self._queue and self._queue[0][0] <= time.monotonic():
                    due.append(heapq.heappop(self._queue))
            for _, _, channel, data in due:
                key = self.out.state if channel == "state" else KEYS.command
                self.session.put(key, data)
            time.sleep(0.0005)

    def close(self) -> None:
        self._stop.set()
        self._thread.join()
        self.session.close()
