"""Pictures of a HalfFold state. The simulator draws them (``_core.Env.render_particles``: a top view
beside a side view, in the one palette, ``_core.PALETTE``); this module only writes text on them and
saves GIFs, with Pillow. No OpenGL context is needed, so it works on a server.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from PIL import Image, ImageDraw

from halffold import _core
from halffold.protocol import EnvTap

__all__ = ["PALETTE", "CAPTION_ROWS", "annotate", "save_gif", "FrameRecorder"]

#: The simulator's palette, name -> (r, g, b).
PALETTE: dict[str, tuple[int, int, int]] = {name: (rgb[0], rgb[1], rgb[2]) for name, rgb in _core.PALETTE}
UPPER = PALETTE["upper"]
BOTTOM = PALETTE["bottom"]
GRIPPER = PALETTE["gripper"]
PLACE = PALETTE["target"]
TABLE = PALETTE["table"]
TEXT = (40, 40, 40)
#: Rows the simulator leaves blank above the panels for a caption.
CAPTION_ROWS = 18


def annotate(frame: np.ndarray, caption: str | None = None) -> np.ndarray:
    """Labels the two panels of a ``render_particles`` picture ("top", "side") and writes
    ``caption`` in its header rows (drawn with ``header=CAPTION_ROWS``)."""
    image = Image.fromarray(np.asarray(frame, dtype=np.uint8))
    draw = ImageDraw.Draw(image)
    header = CAPTION_ROWS if caption else 0
    panel = (image.width - 4) // 2
    draw.text((4, header + 2), "top", fill=TEXT)
    draw.text((panel + 8, header + 2), "side", fill=TEXT)
    if caption:
        draw.text((4, 3), caption, fill=TEXT)
    return np.asarray(image, dtype=np.uint8).copy()


def save_gif(path: str, frames: Sequence[np.ndarray], fps: float = 8.0) -> None:
    """Writes frames (H, W, 3) uint8 as a looping GIF (Pillow; no extra dependency)."""
    if not frames:
        raise ValueError("frames: need at least one frame")
    images = [Image.fromarray(np.asarray(f, dtype=np.uint8)) for f in frames]
    duration = int(round(1000.0 / fps))
    images[0].save(path, save_all=True, append_images=images[1:], duration=duration, loop=0, optimize=False)


class FrameRecorder(EnvTap):
    """Wraps an env for :func:`halffold.agents.rollout`: draws a captioned frame (top and side
    view) after the reset and after each step; the agent sees the env unchanged."""

    def __init__(self, env: Any, name: str, record: bool = True) -> None:
        super().__init__(env)
        self.name, self.record = name, record
        self.frames: list[np.ndarray] = []

    def on_info(self, info: dict[str, Any]) -> None:
        if self.record:
            iou = info.get("final_iou", info["iou"])
            self.frames.append(self.unwrapped.render_rgb(f"{self.name}  step {info['step']}  IoU {iou:.2f}"))
