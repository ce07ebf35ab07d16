# SPDX-License-Identifier: BSD-2-Clause
"""A scaling target for the scale search's tests: a blurred random texture
on a flat background, scaled by a constant factor every frame (and moved a
few pixels sideways), with its true box."""

import cv2
import numpy as np

__all__ = ["zoom_frames"]


def zoom_frames(n, grow, *, width=480, height=360, side=90, shift=0, seed=3, blur=5):
    """``(frames, box0)``: ``n`` RGB frames of a ``side``-pixel square texture
    scaled by ``grow ** k`` in frame ``k`` and moved ``shift * k`` pixels
    right, and its box in frame 0 ``(x, y, w, h)``."""
    if n < 1 or not grow > 0:
        raise ValueError(f"n={n!r} must be >= 1 and grow={grow!r} > 0")
    rng = np.random.default_rng(seed)
    tex = cv2.GaussianBlur(rng.integers(0, 256, (side, side, 3), dtype=np.uint8),
                           (blur, blur), 0)
    frames = []
    for k in range(n):
        s = int(round(side * grow ** k))
        if s > min(width, height):
            raise ValueError(f"frame {k}: a {s}-pixel target does not fit {width}x{height}")
        img = np.full((height, width, 3), 80, np.uint8)
        y0, x0 = height // 2 - s // 2, width // 2 - s // 2 + shift * k
        img[y0:y0 + s, x0:x0 + s] = cv2.resize(tex, (s, s), interpolation=cv2.INTER_LINEAR)
        frames.append(img)
    return frames, (width // 2 - side / 2, height // 2 - side / 2, side, side)
