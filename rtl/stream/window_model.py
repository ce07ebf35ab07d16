# SPDX-License-Identifier: BSD-2-Clause
"""Bit-exact model of window selection at the frame borders.

A window of ``w x h`` pixels centred at ``(cx, cy)`` has its origin at
``(cx - w//2, cy - h//2)``. Pixel ``(i, j)`` of the window is frame pixel
``(clamp(ox + i, 0, fw - 1), clamp(oy + j, 0, fh - 1))``: the frame is
extended by replicating its edge pixels. In the PL, the big window
(``2w x 2h`` at the previous position) is captured from the stream, and every
window inside it is read back with these clamped coordinates, which always
fall inside the captured part.
"""

import numpy as np

__all__ = ["window_index", "extract_window", "clamp_position", "last_pixel"]


def clamp_position(cx, cy, fw, fh):
    """Clamp a window centre to the frame."""
    return min(max(int(cx), 0), fw - 1), min(max(int(cy), 0), fh - 1)


def window_index(cx, cy, w, h, fw, fh):
    """Clamped frame coordinates ``(ys, xs)`` of a window, as 1-D arrays."""
    ox, oy = int(cx) - w // 2, int(cy) - h // 2
    xs = np.clip(np.arange(ox, ox + w), 0, fw - 1)
    ys = np.clip(np.arange(oy, oy + h), 0, fh - 1)
    return ys, xs


def extract_window(img, cx, cy, w, h):
    """Cut a ``h x w`` window centred at ``(cx, cy)`` with edge replication.

    ``img`` has shape ``(fh, fw)`` or ``(fh, fw, c)``; the centre may lie
    anywhere, even outside the frame.
    """
    fh, fw = img.shape[:2]
    ys, xs = window_index(cx, cy, w, h, fw, fh)
    return img[np.ix_(ys, xs)] if img.ndim == 2 else img[ys][:, xs]


def last_pixel(cx, cy, k, w, h, fw, fh):
    """The tracking window's last frame pixel ``(x, y)`` in raster order.

    The tracking window is the ``w x h`` cells of ``2**k`` pixels around the
    cell of ``(cx, cy)`` (``docs/stream.md``, "Sampling step"), clamped into
    the ``fw x fh`` frame; its last pixel is where the PL's position latency
    (LATENCY) counts from.
    """
    for name, v, low in (("k", k, 0), ("w", w, 1), ("h", h, 1), ("fw", fw, 1), ("fh", fh, 1)):
        if not isinstance(v, (int, np.integer)) or v < low:
            raise ValueError(f"{name}={v!r} must be an int >= {low}")
    cx, cy = clamp_position(cx, cy, fw, fh)
    x = min(fw - 1, (((cx >> k) + w // 2) << k) - 1)
    y = min(fh - 1, (((cy >> k) + h // 2) << k) - 1)
    return x, y
