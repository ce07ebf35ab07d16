# SPDX-License-Identifier: BSD-2-Clause
"""Validation of frames and boxes shared by every tracker entry point."""

import numpy as np

__all__ = ["check_frame", "check_box", "box_centre", "box_at"]


def check_frame(frame, name="frame"):
    """A frame is a ``(height, width, 3)`` uint8 RGB array."""
    if not isinstance(frame, np.ndarray):
        raise TypeError(f"{name} must be a numpy array, got {type(frame).__name__}")
    if frame.dtype != np.uint8:
        raise TypeError(f"{name} dtype is {frame.dtype}, expected uint8")
    if frame.ndim != 3 or frame.shape[2] != 3:
        raise ValueError(f"{name} shape {frame.shape} is not (height, width, 3)")
    if frame.shape[0] < 1 or frame.shape[1] < 1:
        raise ValueError(f"{name} shape {frame.shape} is empty")
    return frame


def check_box(box, frame_shape, name="box"):
    """A box is ``(x, y, w, h)`` with ``w, h > 0`` and its centre inside the frame."""
    try:
        x, y, w, h = (float(v) for v in box)
    except (TypeError, ValueError):
        raise TypeError(f"{name} {box!r} must be four numbers (x, y, w, h)") from None
    if not all(np.isfinite(v) for v in (x, y, w, h)):
        raise ValueError(f"{name} {box!r} has a non-finite value")
    if w <= 0 or h <= 0:
        raise ValueError(f"{name} {box!r} has a non-positive size")
    fh, fw = frame_shape[:2]
    cx, cy = x + w / 2, y + h / 2
    if not (0 <= cx < fw and 0 <= cy < fh):
        raise ValueError(f"{name} {box!r} has its centre ({cx:g}, {cy:g}) outside the "
                         f"{fw}x{fh} frame")
    return x, y, w, h


def box_centre(box):
    """Integer window centre of a box: ``round(x + w/2), round(y + h/2)``.

    Window ``[cx - W/2, cx + W/2)`` is centred on ``cx`` in continuous
    coordinates, like the box ``[x, x + w)`` on ``x + w/2``.
    """
    x, y, w, h = box
    return int(np.floor(x + w / 2 + 0.5)), int(np.floor(y + h / 2 + 0.5))


def box_at(cx, cy, size):
    """Box of ``size = (w, h)`` centred on ``(cx, cy)``."""
    w, h = size
    return (cx - w / 2, cy - h / 2, w, h)
