"""Episode videos: third-person frames of the composer physics, annotated, written as mp4 (imageio-ffmpeg).

Rendering needs an OpenGL context: ``MUJOCO_GL=egl`` in the environment before mujoco is imported (the entry
points set it).
"""

from __future__ import annotations

import dataclasses
import os
from pathlib import Path

import numpy as np

CAMERA = "third_person"  # the arena's camera (dexvip.sim.arena)


@dataclasses.dataclass(frozen=True)
class VideoSettings:
    """Frame size (pixels), playback rate (frames/s) and ``every``: render one control step in ``every``."""

    height: int
    width: int
    fps: int
    every: int

    def __post_init__(self):
        # H.264 in yuv420p needs even frame sizes.
        if self.height < 16 or self.width < 16 or self.height % 2 or self.width % 2 or self.fps < 1 or self.every < 1:
            raise ValueError(f"video: even height and width >= 16, fps >= 1 and every >= 1 expected, got {self}")


def render_frame(physics, settings: VideoSettings, caption: str) -> np.ndarray:
    """(H, W, 3) uint8 frame of the third-person camera with ``caption`` drawn on top."""
    frame = physics.render(height=settings.height, width=settings.width, camera_id=CAMERA)
    return annotate(frame, caption)


def annotate(frame: np.ndarray, caption: str) -> np.ndarray:
    """``frame`` with ``caption`` (one or more lines) in white on a dark band at the top-left."""
    from PIL import Image, ImageDraw

    image = Image.fromarray(np.ascontiguousarray(frame))
    draw = ImageDraw.Draw(image)
    left, top, right, bottom = draw.multiline_textbbox((4, 4), caption)
    draw.rectangle((0, 0, right + 4, bottom + 4), fill=(0, 0, 0))
    draw.multiline_text((4, 4), caption, fill=(255, 255, 255))
    return np.asarray(image)


def write_mp4(path: str | os.PathLike, frames: list[np.ndarray], fps: int) -> Path:
    """Write ``frames`` ((H, W, 3) uint8, equal sizes) to an H.264 mp4 at ``fps`` frames/s."""
    import imageio_ffmpeg

    if not frames:
        raise ValueError(f"no frames to write to {path}")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    height, width = frames[0].shape[:2]
    writer = imageio_ffmpeg.write_frames(
        str(path), (width, height), fps=fps, codec="libx264", pix_fmt_out="yuv420p", macro_block_size=1,
        output_params=["-loglevel", "error"],
    )
    writer.send(None)
    for frame in frames:
        writer.send(np.ascontiguousarray(frame, dtype=np.uint8))
    writer.close()
    return path
