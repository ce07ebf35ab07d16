# SPDX-License-Identifier: BSD-2-Clause
"""Numpy models of the video front end at pixel level.

* :func:`draw_box`: the rectangle outline the PL draws on the output video.
* :func:`frame_to_beats` / :func:`beats_to_frame`: the AXI4-Stream video
  words, 4 pixels a 96-bit beat in the Xilinx (UG934) lane and byte order.
* :func:`big_window_pixels`: the in-frame pixels of the big window in the order
  the front end streams them, and :func:`read_back_window`, the clamped
  read-back of a window from such a capture.

Window geometry follows :mod:`rtl.stream.window_model` (a ``w x h`` window
centred at ``(cx, cy)`` has its origin at ``(cx - w//2, cy - h//2)``); this
module calls it rather than restating it.

Beat format
-----------
Pixel ``p`` (``p = 0..3``, leftmost first) of a beat sits in bits
``[24p+23:24p]``; inside a pixel G is in ``[7:0]``, B in ``[15:8]`` and R in
``[23:16]``. Beat words are Python ints (96 bits do not fit a numpy integer).
"""

import numpy as np

from .window_model import window_index

__all__ = ["PPC", "pack_pixel", "unpack_pixel", "frame_to_beats", "beats_to_frame",
           "box_mask", "draw_box", "big_window_pixels", "read_back_window", "BIG_DTYPE",
           "big_dtype", "drawn_side"]

#: Pixels per clock (per beat) of the video stream.
PPC = 4
_BEAT_BYTES = 3 * PPC
#: Channel index (R=0, G=1, B=2) of each byte of a pixel, lowest byte first.
_UG934_ORDER = [1, 2, 0]


def big_dtype(grey_dtype=np.uint8):
    """One captured big-window pixel, in stream order, its grey of
    ``grey_dtype`` (uint8 for 8-bit grey, uint16 for 10-bit)."""
    return np.dtype([("row", np.int32), ("col", np.int32), ("grey", grey_dtype),
                     ("in_win", np.bool_)])


#: A captured pixel of 8-bit grey (:func:`big_dtype`).
BIG_DTYPE = big_dtype()


def _check_frame(frame):
    if not isinstance(frame, np.ndarray) or frame.dtype != np.uint8:
        raise TypeError(f"frame must be a uint8 numpy array, got {type(frame).__name__} "
                        f"{getattr(frame, 'dtype', '')}")
    if frame.ndim != 3 or frame.shape[2] != 3:
        raise ValueError(f"frame shape {frame.shape} is not (height, width, 3)")


def pack_pixel(r, g, b):
    """The 24-bit UG934 word of one RGB pixel."""
    return (int(g) & 0xFF) | ((int(b) & 0xFF) << 8) | ((int(r) & 0xFF) << 16)


def unpack_pixel(word):
    """``(r, g, b)`` of a 24-bit UG934 pixel word."""
    return (word >> 16) & 0xFF, word & 0xFF, (word >> 8) & 0xFF


def frame_to_beats(frame):
    """Beat words of an RGB frame, one list of ints per line.

    Parameters
    ----------
    frame : ndarray of uint8, shape (height, width, 3)
        Channels R, G, B; ``width`` a multiple of 4.

    Returns
    -------
    list of list of int
        ``width // 4`` 96-bit words per line.
    """
    _check_frame(frame)
    fh, fw, _ = frame.shape
    if fw % PPC:
        raise ValueError(f"frame width {fw} is not a multiple of {PPC}")
    raw = np.ascontiguousarray(frame[:, :, _UG934_ORDER]).reshape(fh, fw * 3).tobytes()
    line = fw * 3
    return [[int.from_bytes(raw[y * line + k:y * line + k + _BEAT_BYTES], "little")
             for k in range(0, line, _BEAT_BYTES)] for y in range(fh)]


def beats_to_frame(lines):
    """Inverse of :func:`frame_to_beats`: lines of beat words to an RGB frame.

    Every line must hold the same number of beats.
    """
    lines = [list(l) for l in lines]
    if not lines:
        raise ValueError("no lines")
    nb = len(lines[0])
    if nb == 0 or any(len(l) != nb for l in lines):
        raise ValueError(f"lines have inconsistent or zero lengths {sorted({len(l) for l in lines})}")
    raw = b"".join(int(w).to_bytes(_BEAT_BYTES, "little") for l in lines for w in l)
    ug = np.frombuffer(raw, dtype=np.uint8).reshape(len(lines), nb * PPC, 3)
    out = np.empty_like(ug)
    out[:, :, _UG934_ORDER] = ug
    return out


def drawn_side(size_q):
    """The side the overlay draws for a SIZE field (Q.SIZE_FRAC pixels):
    rounded half up to whole pixels, saturated to the box's width."""
    from ..spec.params import BOX_SIZE_WIDTH
    from ..spec.regmap import SIZE_FRAC
    return min((int(size_q) + (1 << (SIZE_FRAC - 1))) >> SIZE_FRAC, (1 << BOX_SIZE_WIDTH) - 1)


def box_mask(fw, fh, box_x, box_y, box_w, box_h, thick):
    """Pixels of a ``(fh, fw)`` frame on the box outline.

    The outer rectangle is ``x in [x0, x0 + box_w)``, ``y in [y0, y0 + box_h)``
    with ``x0 = box_x - box_w//2``, ``y0 = box_y - box_h//2``; the outline is
    the outer rectangle minus the rectangle shrunk by ``thick`` on every side
    (empty when the box is thinner than ``2*thick``). Anything outside the
    frame is clipped.
    """
    for name, v in (("box_w", box_w), ("box_h", box_h)):
        if int(v) < 0:
            raise ValueError(f"{name}={v!r} must not be negative")
    if int(thick) < 1:
        raise ValueError(f"thick={thick!r} must be at least 1 (pixels)")
    x0, y0 = int(box_x) - int(box_w) // 2, int(box_y) - int(box_h) // 2
    x1, y1 = x0 + int(box_w), y0 + int(box_h)
    t = int(thick)
    xs = np.arange(fw)[None, :]
    ys = np.arange(fh)[:, None]
    outer = (xs >= x0) & (xs < x1) & (ys >= y0) & (ys < y1)
    inner = (xs >= x0 + t) & (xs < x1 - t) & (ys >= y0 + t) & (ys < y1 - t)
    return outer & ~inner


def draw_box(frame_rgb_uint8, box_x, box_y, box_w, box_h, thick, colour_rgb):
    """A copy of the frame with the box outline painted in ``colour_rgb``.

    Parameters
    ----------
    frame_rgb_uint8 : ndarray of uint8, shape (height, width, 3)
    box_x, box_y : int
        Box centre (may lie outside the frame).
    box_w, box_h : int
        Box size in pixels.
    thick : int
        Line thickness in pixels (the register holds ``thick - 1``).
    colour_rgb : tuple of 3 int
        ``(R, G, B)``.
    """
    _check_frame(frame_rgb_uint8)
    if len(colour_rgb) != 3 or not all(0 <= int(c) <= 255 for c in colour_rgb):
        raise ValueError(f"colour_rgb={colour_rgb!r} must be three values in 0..255")
    fh, fw, _ = frame_rgb_uint8.shape
    out = frame_rgb_uint8.copy()
    out[box_mask(fw, fh, box_x, box_y, box_w, box_h, thick)] = np.array(colour_rgb, dtype=np.uint8)
    return out


def _big_geometry(pos_x, pos_y, win_w, win_h, fw, fh):
    """Clamped and unclamped frame coordinates of the big window's columns/rows."""
    bw, bh = 2 * win_w, 2 * win_h
    ys, xs = window_index(pos_x, pos_y, bw, bh, fw, fh)
    ox, oy = int(pos_x) - bw // 2, int(pos_y) - bh // 2   # window_model's origin convention
    return ys, xs, oy + np.arange(bh), ox + np.arange(bw)


def big_window_pixels(grey_frame, pos_x, pos_y, win_w, win_h):
    """The in-frame pixels of the big window in stream (raster) order.

    The big window is ``2*win_w x 2*win_h`` centred at ``(pos_x, pos_y)``;
    only pixels whose frame coordinates lie inside the frame are returned.

    Returns
    -------
    ndarray of ``big_dtype(grey_frame.dtype)``
        Fields ``row``, ``col`` (coordinates inside the big window), ``grey``
        (of the frame's dtype) and ``in_win`` (inside the ``win_w x win_h``
        tracking window at the same centre).
    """
    if not isinstance(grey_frame, np.ndarray) or grey_frame.ndim != 2:
        raise ValueError("grey_frame must be a 2-D array")
    fh, fw = grey_frame.shape
    ys, xs, yr, xr = _big_geometry(pos_x, pos_y, win_w, win_h, fw, fh)
    rows = np.flatnonzero(ys == yr)   # clamping left them alone: inside the frame
    cols = np.flatnonzero(xs == xr)
    out = np.zeros(len(rows) * len(cols), dtype=big_dtype(grey_frame.dtype))
    if out.size == 0:
        return out
    rr, cc = np.meshgrid(rows, cols, indexing="ij")
    out["row"] = rr.ravel()
    out["col"] = cc.ravel()
    out["grey"] = grey_frame[yr[rr], xr[cc]].ravel()
    # the tracking window starts win/2 into the big one (both centred at pos)
    out["in_win"] = ((rr >= win_h // 2) & (rr < win_h // 2 + win_h)
                     & (cc >= win_w // 2) & (cc < win_w // 2 + win_w)).ravel()
    return out


def read_back_window(captured, pos_x, pos_y, big_pos_x, big_pos_y, win_w, win_h, fw, fh):
    """Read a ``win_w x win_h`` window centred at ``(pos_x, pos_y)`` back from
    a big-window capture with clamped coordinates (edge replication), as the
    core does.

    Parameters
    ----------
    captured : ndarray of :func:`big_dtype`
        The capture of the big window centred at ``(big_pos_x, big_pos_y)``.
    fw, fh : int
        Frame size.

    Returns
    -------
    ndarray of the capture's grey dtype, shape (win_h, win_w)
        Equal to ``window_model.extract_window(grey_frame, pos_x, pos_y, win_w,
        win_h)`` whenever every clamped coordinate falls inside the capture,
        which holds for any centre within ``win/2`` of the capture's centre
        once both are clamped to the frame.

    Raises
    ------
    ValueError
        When a clamped coordinate is not in the capture.
    """
    bx0, by0 = int(big_pos_x) - win_w, int(big_pos_y) - win_h
    store = {(int(r), int(c)): int(g) for r, c, g in zip(captured["row"], captured["col"],
                                                           captured["grey"])}
    ys, xs = window_index(pos_x, pos_y, win_w, win_h, fw, fh)
    out = np.zeros((win_h, win_w), dtype=captured["grey"].dtype)
    for j, y in enumerate(ys):
        for i, x in enumerate(xs):
            key = (int(y) - by0, int(x) - bx0)
            if key not in store:
                raise ValueError(f"frame pixel ({x}, {y}) of the window is not in the capture")
            out[j, i] = store[key]
    return out

