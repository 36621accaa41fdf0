"""MP4 recording of the simulated robot: MuJoCo's offscreen renderer, encoded by imageio-ffmpeg.

Headless machines need an offscreen GL: ``MUJOCO_GL=egl`` (or ``osmesa``) set before ``mujoco`` is
first imported. Rendering a 640×480 frame takes ~50–70 ms with software EGL, so frames are taken
every ``every`` cycles. Anything missing raises a :class:`~taskqp.errors.TaskqpError` whose message is
one line the caller can print before going on without video.
"""

from __future__ import annotations

import os
from collections.abc import Generator
from pathlib import Path
from types import TracebackType
from typing import Any

import mujoco
import numpy as np

from taskqp.errors import TaskqpError


class Recorder:
    """Call :meth:`capture` once per control cycle; every ``every``-th call adds a frame.

    ``fps`` is the playback rate: ``1 / (every × control_dt)`` plays back in real time (Pepper, one
    frame every 4 cycles: 20.8 fps).
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        path: str | Path,
        *,
        fps: float = 1 / (4 * 0.012),
        every: int = 1,
        width: int = 640,
        height: int = 480,
        camera: mujoco.MjvCamera | None = None,
    ) -> None:
        self.data = data
        self.path = Path(path)
        self.every = max(1, every)
        self.frames = 0
        self._calls = 0
        self._camera = camera if camera is not None else default_camera()
        try:
            import imageio_ffmpeg
        except ImportError:
            raise TaskqpError("video: imageio-ffmpeg is missing (pip install 'taskqp[video]')") from None
        try:
            self._renderer = mujoco.Renderer(model, height=height, width=width)
        except Exception as exc:  # the GL backends raise assorted types
            backend = os.environ.get("MUJOCO_GL", "unset")
            reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
            raise TaskqpError(
                f"video: cannot render offscreen (MUJOCO_GL={backend}; try MUJOCO_GL=egl): {reason}"
            ) from None
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._writer: Generator[Any, Any, None] | None = imageio_ffmpeg.write_frames(
            str(self.path), (width, height), fps=fps, codec="libx264", quality=7, macro_block_size=8
        )
        try:
            self._writer.send(None)  # starts ffmpeg
        except (OSError, RuntimeError) as exc:
            raise TaskqpError(f"video: cannot start the encoder: {exc}") from None

    def capture(self) -> None:
        """Add a frame of the current state if this is an ``every``-th call."""
        self._calls += 1
        if (self._calls - 1) % self.every:
            return
        if self._writer is None:
            raise TaskqpError("video: the recorder is closed")
        self._renderer.update_scene(self.data, camera=self._camera)
        frame: np.ndarray = self._renderer.render()
        self._writer.send(np.ascontiguousarray(frame))
        self.frames += 1

    def close(self) -> None:
        """Finish the file; safe to call twice."""
        if self._writer is not None:
            self._writer.close()
            self._renderer.close()
            self._writer = None

    def __enter__(self) -> Recorder:
        return self

    def __exit__(
        self, kind: type[BaseException] | None, value: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.close()


def default_camera() -> mujoco.MjvCamera:
    """Three-quarter view of a standing Pepper from its front left."""
    camera = mujoco.MjvCamera()
    camera.type = mujoco.mjtCamera.mjCAMERA_FREE
    camera.lookat[:] = (0.0, 0.05, 0.8)  # m
    camera.distance = 2.2  # m
    camera.azimuth = 210.0  # deg
    camera.elevation = -15.0  # deg
    return camera
