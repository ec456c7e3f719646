"""Frames of the stance model: the body, the ground, COP and COM markers and the ankle
torque as an arrow. Pillow only (matplotlib's own dependency), fast enough for video."""

from __future__ import annotations

import numpy as np
from PIL import Image, ImageDraw


def render_frame(params, theta: float, *, cop: float | None = None, tau: float = 0.0,
                 size: int = 400, lean_gain: float = 1.0) -> np.ndarray:
    """An RGB frame (size, size, 3) uint8 of a body leaning theta rad.

    cop: centre of pressure, m (drawn on the ground, exaggerated like the lean);
    tau: applied ankle torque, N m (arrow length tau/tau_max of the foot length);
    lean_gain: magnifies theta and the COP for visibility (sway is millimetres)."""
    img = Image.new("RGB", (size, size), (250, 250, 247))
    draw = ImageDraw.Draw(img)
    ground_y = int(size * 0.85)
    ankle = (size / 2, ground_y)
    body_px = size * 0.62
    shown = float(np.clip(theta * lean_gain, -np.pi / 2, np.pi / 2))
    com = (ankle[0] + body_px * np.sin(shown), ankle[1] - body_px * np.cos(shown))
    px_per_m = body_px / params.length
    draw.line([(0, ground_y), (size, ground_y)], fill=(90, 90, 90), width=3)
    foot = 0.26 * px_per_m  # a 26 cm foot
    draw.rectangle([ankle[0] - 0.25 * foot, ground_y - 6, ankle[0] + 0.75 * foot, ground_y], fill=(160, 160, 160))
    draw.line([ankle, com], fill=(40, 70, 140), width=8)
    r = size * 0.035
    draw.ellipse([com[0] - r, com[1] - r, com[0] + r, com[1] + r], fill=(40, 70, 140))
    # COM projected to the ground, and COP.
    com_x = ankle[0] + px_per_m * params.length * np.sin(theta) * lean_gain
    draw.polygon([(com_x, ground_y + 4), (com_x - 7, ground_y + 16), (com_x + 7, ground_y + 16)], fill=(40, 70, 140))
    if cop is not None:
        cop_x = float(np.clip(ankle[0] + px_per_m * cop * lean_gain, 0, size))
        draw.ellipse([cop_x - 6, ground_y + 18, cop_x + 6, ground_y + 30], fill=(200, 60, 40))
    # Torque arrow above the ankle: right for positive (forward) torque.
    frac = float(np.clip(tau / params.tau_max, -1, 1))
    if abs(frac) > 1e-3:
        y = ground_y - 30
        x1 = ankle[0] + frac * foot * 2.0
        draw.line([(ankle[0], y), (x1, y)], fill=(30, 140, 60), width=4)
        head = 8 * np.sign(frac)
        draw.polygon([(x1 + head, y), (x1, y - 6), (x1, y + 6)], fill=(30, 140, 60))
    return np.asarray(img, dtype=np.uint8)
