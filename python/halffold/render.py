"""Headless drawing of a HalfFold state: a top view and a side view, with numpy and Pillow only.

No OpenGL context is needed, so it works on a server. Upper-half particles (the half being
folded) are orange, bottom-half ones blue; the gripper is a dark cross, the place a green ring.
The colours of the things the cameras also draw come from the simulator's one palette
(``_core.PALETTE``), so this view and the camera images agree.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from PIL import Image, ImageDraw

from halffold import _core

__all__ = ["View", "render_frame", "save_gif"]

#: The simulator's palette, name -> (r, g, b).
PALETTE: dict[str, tuple[int, int, int]] = {name: (rgb[0], rgb[1], rgb[2]) for name, rgb in _core.PALETTE}
UPPER = PALETTE["upper"]
BOTTOM = PALETTE["bottom"]
GRIPPER = PALETTE["gripper"]
PLACE = PALETTE["target"]
TABLE = PALETTE["table"]
#: This view's own paper and ink (the cameras see a dark room instead).
BACKGROUND = (250, 250, 248)
TEXT = (40, 40, 40)


@dataclass(frozen=True)
class View:
    """What the frame shows: a square of ``2 * half_extent`` metres around ``center`` (xy).

    ``panel`` is the side of each of the two panels in pixels; ``dot`` the particle radius in metres.
    """

    center: tuple[float, float] = (0.0, 0.0)
    half_extent: float = 0.2
    panel: int = 320
    dot: float = 0.004


def render_frame(
    points: np.ndarray,
    labels: np.ndarray,
    gripper: Sequence[float],
    place: Sequence[float],
    view: View = View(),
    caption: str | None = None,
) -> np.ndarray:
    """An RGB image (H, W, 3) uint8: the top view (x right, y up) left of the side view (x right,
    z up, seen from -y). ``points`` (P, 3) in metres, ``labels`` (P,) with 1 for upper."""
    pts = np.asarray(points, dtype=np.float64)
    lab = np.asarray(labels)
    g = np.asarray(gripper, dtype=np.float64)
    q = np.asarray(place, dtype=np.float64)
    size = view.panel
    scale = size / (2.0 * view.half_extent)
    cx, cy = view.center
    header = 18 if caption else 0
    img = Image.new("RGB", (2 * size + 4, size + header), BACKGROUND)
    draw = ImageDraw.Draw(img)
    r = max(1.5, view.dot * scale)

    def top(x: float, y: float) -> tuple[float, float]:
        return ((x - cx + view.half_extent) * scale, header + (view.half_extent - (y - cy)) * scale)

    z0 = size * 0.85  # the table's pixel row in the side view

    def side(x: float, z: float) -> tuple[float, float]:
        return (size + 4 + (x - cx + view.half_extent) * scale, header + z0 - z * scale)

    # Side view table.
    draw.rectangle([size + 4, header + z0, 2 * size + 4, header + size], fill=TABLE)
    draw.line([size + 2, header, size + 2, header + size], fill=(180, 180, 180), width=1)

    colours = [BOTTOM if label == 0 else UPPER for label in lab]
    for i in np.argsort(pts[:, 2], kind="stable"):  # low first: the top layer stays visible
        x, y = top(pts[i, 0], pts[i, 1])
        draw.ellipse([x - r, y - r, x + r, y + r], fill=colours[i])
    for i in np.argsort(-pts[:, 1], kind="stable"):  # far (large y) first
        x, y = side(pts[i, 0], pts[i, 2])
        draw.ellipse([x - r, y - r, x + r, y + r], fill=colours[i])

    ring = max(4.0, 0.012 * scale)
    for to_px, (a, b) in ((top, (q[0], q[1])), (side, (q[0], q[2]))):
        x, y = to_px(a, b)
        draw.ellipse([x - ring, y - ring, x + ring, y + ring], outline=PLACE, width=2)
    for to_px, (a, b) in ((top, (g[0], g[1])), (side, (g[0], g[2]))):
        x, y = to_px(a, b)
        draw.line([x - ring, y - ring, x + ring, y + ring], fill=GRIPPER, width=3)
        draw.line([x - ring, y + ring, x + ring, y - ring], fill=GRIPPER, width=3)

    draw.text((4, header + 2), "top", fill=TEXT)
    draw.text((size + 8, header + 2), "side", fill=TEXT)
    if caption:
        draw.text((4, 3), caption, fill=TEXT)
    return np.asarray(img, dtype=np.uint8).copy()


def save_gif(path: str, frames: Sequence[np.ndarray], fps: float = 8.0) -> None:
    """Writes frames (H, W, 3) uint8 as a looping GIF (Pillow; no extra dependency)."""
    if not frames:
        raise ValueError("frames: need at least one frame")
    images = [Image.fromarray(np.asarray(f, dtype=np.uint8)) for f in frames]
    duration = int(round(1000.0 / fps))
    images[0].save(path, save_all=True, append_images=images[1:], duration=duration, loop=0, optimize=False)
