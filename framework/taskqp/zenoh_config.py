"""Zenoh session configuration for the two ends of the robot link (docs/zenoh.md).

The defaults keep everything on loopback: multicast scouting off (a default Zenoh peer scouts and
listens on every interface), the robot process listening on ``tcp/127.0.0.1:7447`` and the controller
connecting to it; embedded peers, no router. ``etc/zenoh/{robot,controller}.json5`` spell the same
defaults out; the other files there are starting points for two machines.
"""

from __future__ import annotations

import json
import re
import socket
from pathlib import Path
from typing import Any, Literal

import zenoh

from taskqp.errors import ConfigError, InterfaceError

Role = Literal["robot", "controller"]
DEFAULT_PORT = 7447
DEFAULT_ENDPOINT = f"tcp/127.0.0.1:{DEFAULT_PORT}"

# Retry quickly so that whichever end starts first, the link is up a fraction of a second after the other.
_RETRY = {"period_init_ms": 100, "period_max_ms": 1000, "period_increase_factor": 2}


def free_loopback_port() -> int:
    """A TCP port on 127.0.0.1 nobody listens on now: runs side by side must not share 7447."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def default_config(role: Role, endpoint: str = DEFAULT_ENDPOINT) -> dict[str, Any]:
    """The loopback configuration of ``role`` as a JSON-able dict."""
    listen = [endpoint] if role == "robot" else []
    connect = [endpoint] if role == "controller" else []
    return {
        "mode": "peer",
        "listen": {"endpoints": listen},
        "connect": {"endpoints": connect, "retry": dict(_RETRY)},
        "scouting": {"multicast": {"enabled": False}, "gossip": {"enabled": True}},
    }


def _with_port(endpoint: str, port: int) -> str:
    locator, sep, params = endpoint.partition("#")
    new, count = re.subn(r":\d+$", f":{port}", locator)
    if not count:
        raise ConfigError(f"cannot set a port on endpoint {endpoint!r}")
    return new + sep + params


def load_config(
    role: Role, path: str | Path | None = None, *, endpoint: str | None = None, port: int | None = None
) -> zenoh.Config:
    """The Zenoh config of ``role``: a JSON5 file (or the loopback default), then the overrides.

    ``endpoint`` replaces the robot's listen endpoints or the controller's connect endpoints (the
    connect endpoints of either in client mode); ``port`` then replaces the port of each of them (tests
    run on free ports this way).
    """
    if path is None:
        config = zenoh.Config.from_json5(json.dumps(default_config(role)))
    else:
        try:
            config = zenoh.Config.from_file(str(path))
        except zenoh.ZError as exc:
            if not Path(path).is_file():
                raise ConfigError("file not found", file=str(path)) from None
            raise ConfigError(f"invalid Zenoh config: {exc}", file=str(path)) from None
    if endpoint is None and port is None:
        return config
    client = json.loads(config.get_json("mode") or "null") == "client"  # a client only connects (to a router)
    key = "listen/endpoints" if role == "robot" and not client else "connect/endpoints"
    endpoints = [endpoint] if endpoint is not None else _endpoints(config.get_json(key))
    if port is not None:
        if not endpoints:
            raise ConfigError(
                f"--port given but the Zenoh config has no {key} to apply it to",
                file=str(path) if path else None,
            )
        endpoints = [_with_port(e, port) for e in endpoints]
    try:
        config.insert_json5(key, json.dumps(endpoints))
    except zenoh.ZError as exc:
        raise ConfigError(
            f"invalid endpoint in {endpoints}: {exc}", file=str(path) if path else None
        ) from None
    return config


def _endpoints(value: Any) -> list[str]:
    if isinstance(value, str):  # get_json returns a JSON string
        value = json.loads(value)
    if isinstance(value, dict):  # per-mode form {router: [...], peer: [...]}
        value = value.get("peer", [])
    return [str(v) for v in value or []]


def open_session(
    role: Role, path: str | Path | None = None, *, endpoint: str | None = None, port: int | None = None
) -> zenoh.Session:
    """Open a Zenoh session for ``role``; failures (e.g. the port already taken) become InterfaceError."""
    config = load_config(role, path, endpoint=endpoint, port=port)
    try:
        return zenoh.open(config)
    except zenoh.ZError as exc:
        where = endpoint or (f"port {port}" if port else "the configured endpoints")
        raise InterfaceError(f"cannot open a Zenoh session ({role}, {where}): {exc}") from None
