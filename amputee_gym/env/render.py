"""Headless drawing of a walker (PIL), in the source's colours (Fig. 4.11)."""

from __future__ import annotations

import math
import os

import numpy as np

from ..recording.rerun_log import COLOURS, drawn_strokes

WIDTH, HEIGHT = 480, 320
SCALE = 180.0  # pixels per metre


def draw_walker(model, cs, state, slope: float, width: int = WIDTH, height: int = HEIGHT) -> np.ndarray:
    """An RGB image (height × width × 3, uint8) of the walker on its slope, centred on the hip."""
    from PIL import Image, ImageDraw

    q = cs.positions(state.z, state.p)
    c, s = math.cos(slope), math.sin(slope)
    R = np.array([[c, s], [-s, c]])  # slope frame -> view with gravity down
    xy = q.reshape(-1, 3)[:, :2]
    centre = (R @ xy[np.argmax(xy[:, 1])]) if len(xy) else np.zeros(2)

    def px(p: np.ndarray) -> tuple[float, float]:
        v = R @ p
        return (width / 2 + SCALE * (v[0] - centre[0]), height * 0.9 - SCALE * v[1])

    img = Image.new("RGB", (width, height), (245, 245, 240))
    d = ImageDraw.Draw(img)
    g0, g1 = np.array([centre[0] / c - 3.0, 0.0]), np.array([centre[0] / c + 3.0, 0.0])
    d.line([px(g0), px(g1)], fill=COLOURS["ground"], width=3)
    for pts, stroke, _ in drawn_strokes(model, cs, q):
        d.line([px(p) for p in pts], fill=stroke.colour, width=4 if stroke.heavy else 3)
    masses = cs.masses.reshape(-1, 3)[:, 0]
    for k, m in enumerate(masses):
        if m > 0.5:
            x, y = px(xy[k])
            r = 3 + 2 * math.log1p(m)
            d.ellipse([x - r, y - r, x + r, y + r], fill=COLOURS["mass"])
    for foot in model.feet:
        x, y = px(xy[model.nodes.index(foot.node)])
        colour = (220, 0, 180) if foot.name in state.active else (160, 160, 160)
        d.ellipse([x - 4, y - 4, x + 4, y + 4], outline=colour, width=2)
    return np.asarray(img, dtype=np.uint8)


class HumanViewer:
    """A matplotlib window, where a display exists."""

    def __init__(self) -> None:
        if not os.environ.get("DISPLAY") and os.name != "nt":
            import gymnasium as gym

            gym.logger.warn("render_mode='human' needs a display; none found (use 'rgb_array' headless)")
            self.ok = False
            return
        import matplotlib.pyplot as plt

        self.ok = True
        self.plt = plt
        plt.ion()
        self.fig, self.ax = plt.subplots()
        self.ax.axis("off")
        self.im = None

    def show(self, img: np.ndarray) -> None:
        if not self.ok:
            return
        if self.im is None:
            self.im = self.ax.imshow(img)
        else:
            self.im.set_data(img)
        self.plt.pause(0.001)

    def close(self) -> None:
        if getattr(self, "ok", False):
            self.plt.close(self.fig)
