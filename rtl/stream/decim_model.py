# SPDX-License-Identifier: BSD-2-Clause
"""Bit-exact model of the size-adaptive sampling: box averaging by a
power-of-two step.

With ``k = INIT_POS.decim`` and ``s = 2**k``, the frame is cut into *cells*
of ``s x s`` pixels on a grid aligned to multiples of ``s``: cell ``(v, u)``
holds frame pixels ``x in [s*u, s*u + s)``, ``y in [s*v, s*v + s)``. A cell's
value is the rounded mean of its grey pixels::

    D[v, u] = (sum of the s*s grey values + (s*s >> 1)) >> (2*k)

(half up; ``k = 0`` is the grey itself). Only whole cells exist: the
decimated frame is ``(fh >> k) x (fw >> k)``, and the pixels of a partial
cell at the right or bottom edge never reach a window. Every window the
tracker reads at step ``s`` is cut from ``D`` with the edge replication of
:mod:`rtl.stream.window_model`, centred on the cell ``(cx >> k, cy >> k)``
that holds the full-resolution centre ``(cx, cy)``.

Box averaging of aligned cells is the prefilter: each window pixel is the
mean of exactly the pixels it stands for, so nothing aliases beyond what a
box filter passes, and it costs one adder per lane and a line of ``2W``
column accumulators in the PL.
"""

import numpy as np

from .grey_model import grey_model
from .window_model import extract_window, window_index

__all__ = ["decimate", "decimated_size", "cell_of", "decimated_window", "check_decim",
           "window_cells", "cell_pixel_index", "cell_grid", "cell_pixels"]


def check_decim(k, decim_max):
    """``k`` as an int in ``0..decim_max``, or ``ValueError``."""
    if not isinstance(k, (int, np.integer)) or isinstance(k, bool) or not 0 <= int(k) <= decim_max:
        raise ValueError(f"decim={k!r} must be an int in 0..{decim_max}")
    return int(k)


def decimated_size(fw, fh, k):
    """``(fw >> k, fh >> k)``: the whole cells of a ``fw x fh`` frame."""
    return fw >> k, fh >> k


def cell_of(x, k):
    """The cell (column or row) holding full-resolution coordinate ``x``."""
    return int(x) >> k


def decimate(grey, k):
    """Cell means of a grey image, bit-exact with the front end.

    Parameters
    ----------
    grey : numpy.ndarray, shape (fh, fw)
        Unsigned grey (uint8 or uint16), as :func:`rtl.stream.grey_model.grey_model`.
    k : int
        log2 of the step, ``>= 0``.

    Returns
    -------
    numpy.ndarray, shape ``(fh >> k, fw >> k)``, the dtype of ``grey``.
    """
    if grey.ndim != 2:
        raise ValueError(f"grey must be 2-D, got shape {grey.shape}")
    if k == 0:
        return grey
    s = 1 << k
    dw, dh = decimated_size(grey.shape[1], grey.shape[0], k)
    if dw == 0 or dh == 0:
        raise ValueError(f"a {grey.shape[1]}x{grey.shape[0]} frame has no whole {s}x{s} cell")
    g = grey[:dh * s, :dw * s].astype(np.int64)
    sums = g.reshape(dh, s, dw, s).sum(axis=(1, 3))
    return ((sums + (s * s >> 1)) >> (2 * k)).astype(grey.dtype)


def decimated_window(grey, cx, cy, k, w, h):
    """The ``h x w`` window of cells centred on the cell of ``(cx, cy)``."""
    return extract_window(decimate(grey, k), cell_of(cx, k), cell_of(cy, k), w, h)


def window_cells(rgb, cx, cy, k, w, h, weights, grey_bits):
    """:func:`decimated_window` of the grey of an RGB frame, computing the
    grey of only the pixels the window's cells hold (a 4K frame costs a
    window's worth of work, not a frame's).

    Parameters
    ----------
    rgb : numpy.ndarray of uint8, shape (fh, fw, 3)
    cx, cy : int
        Full-resolution centre.
    k, w, h : int
        log2 step and window size in cells.
    weights, grey_bits
        As :func:`rtl.stream.grey_model.grey_model`.
    """
    if k == 0:
        return grey_model(extract_window(rgb, cx, cy, w, h), weights, grey_bits)
    s = 1 << k
    fy, fx = cell_pixel_index(cx, cy, k, w, h, rgb.shape[1], rgb.shape[0])
    g = grey_model(rgb[fy][:, fx], weights, grey_bits)
    sums = g.astype(np.int64).reshape(h, s, w, s).sum(axis=(1, 3))
    return ((sums + (s * s >> 1)) >> (2 * k)).astype(g.dtype)


def cell_pixel_index(cx, cy, k, w, h, fw, fh):
    """Frame rows and columns ``(fy, fx)`` of the pixels of a ``w x h``
    window of cells centred on the cell of ``(cx, cy)``: ``h * 2**k`` rows
    and ``w * 2**k`` columns, cell by cell (edge cells replicated)."""
    s = 1 << k
    dw, dh = decimated_size(fw, fh, k)
    if dw == 0 or dh == 0:
        raise ValueError(f"a {fw}x{fh} frame has no whole {s}x{s} cell")
    return cell_pixels(*window_index(cell_of(cx, k), cell_of(cy, k), w, h, dw, dh), k)


def cell_pixels(ys, xs, k):
    """Frame rows and columns ``(fy, fx)`` of the cells at the rows ``ys``
    and columns ``xs`` (1-D cell indexes) at step ``2**k``: ``2**k`` pixels
    per cell, cell by cell."""
    s = 1 << k
    ys, xs = np.asarray(ys, dtype=np.int64), np.asarray(xs, dtype=np.int64)
    return (ys[:, None] * s + np.arange(s)).ravel(), (xs[:, None] * s + np.arange(s)).ravel()


def cell_grid(rgb, ys, xs, k, weights, grey_bits):
    """The cells at the outer grid of cell rows ``ys`` and columns ``xs``
    (1-D arrays of whole cells of the frame), as :func:`window_cells` computes
    them: the grey of only the pixels they hold."""
    if k == 0:
        return grey_model(rgb[np.asarray(ys)][:, np.asarray(xs)], weights, grey_bits)
    s = 1 << k
    fy, fx = cell_pixels(ys, xs, k)
    g = grey_model(rgb[fy][:, fx], weights, grey_bits)
    sums = g.astype(np.int64).reshape(len(ys), s, len(xs), s).sum(axis=(1, 3))
    return ((sums + (s * s >> 1)) >> (2 * k)).astype(g.dtype)
