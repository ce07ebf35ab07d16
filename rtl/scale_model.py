# SPDX-License-Identifier: BSD-2-Clause
"""Bit-exact model of the scale search: the window read at a scale, and the
per-frame choice among three scales.

Scale
-----
A target's scale is ``z``, the step between two window samples in cells
(``Q.scale_frac``, ``ONE = 2**scale_frac`` is one cell): the window covers
``W * z`` cells of ``2**k`` pixels. Sample ``i`` of an axis of ``n`` samples
centred on the cell ``c`` lies at the cell coordinate::

    u_i = (c << F) + (i - n/2) * z                  # Q.F cells, F = scale_frac
    x0  = u_i >> F,  fx = (u_i >> (F - B)) & (2**B - 1)    # B = bilin_frac

and is the bilinear mean of cells ``x0`` and ``x0 + 1`` (and the same along
y)::

    top = A * 2**B + (B' - A) * fx,  bot = C * 2**B + (D - C) * fx
    v   = (top * 2**B + (bot - top) * fy + 2**(2B-1)) >> 2B

with both cell coordinates clamped into the frame's cells and into the
captured big window (``[max(0, bx), min(fc - 1, bx + 2n - 1)]``, ``bx`` its
first cell). At ``z = ONE`` every ``fx`` is 0 and this is the unscaled window
of :mod:`rtl.stream.decim_model` exactly, so a tracker with the scale search
off is the tracker without it.

The choice
----------
With ``SCALE.step = s != 0`` (``1/2**STEP_FRAC`` units), each frame runs the
tracking pass at ``z``, then at ``z_dn = z - (z*s >> STEP_FRAC)`` and
``z_up = z + (z*s >> STEP_FRAC)`` (each only if allowed, :func:`allowed`). A
candidate wins over the centre only with ``PSR > PSR_centre + margin``,
the second over the first with a larger PSR (PSR, not the peak, picks the
scale: by peak the box drifts to larger scales). The centre pass's peak
moves the position (:func:`scaled_coordinate` at ``z``), so the position is
known before the candidates run; the winner chooses only the scale. Unless
the frame coasts (by the centre's PSR), the scale becomes the winner's, the net step count ``n`` moves by one and the box size
(``SIZE``, Q.size_frac pixels) is scaled with the same rule; the update reads
its window at the new scale. Runaway growth is bounded by ``|n| <=
SCALE.limit`` and by the step range.

Then the scale is brought back to ``(ONE/2, ONE]`` by the sampling step
(:func:`renormalise`): above ``ONE`` the step doubles and ``z`` halves, below
``ONE/2`` (and ``k > 0``) the step halves and ``z`` doubles. So windows are
never sampled coarser than a cell (no aliasing: the box average is the
prefilter). At ``k = decim_max`` the scale cannot pass ``ONE``; at ``k = 0``
it may shrink to ``ONE/4`` (targets below 16 px, upsampled).
"""

import numpy as np

from .spec.regmap import SCALE_MARGIN_FRAC, SCALE_STEP_FRAC, SIZE_FRAC, SIZE_WIDTH

__all__ = ["one", "axis", "bilinear", "scaled_window", "corners", "big_bounds", "step_product",
           "candidates", "allowed", "scaled_coordinate", "renormalise", "choose", "size_after",
           "reported_size",
           "SCALE_MARGIN_FRAC"]


def one(params):
    """``z`` of one cell per sample."""
    return 1 << params.scale_frac


def axis(c, z, n, lo, hi, params):
    """``(a, b, frac)``: the two clamped cells and the weight of the second,
    per sample of an axis of ``n`` samples centred on cell ``c`` at scale
    ``z``, cells clamped into ``[lo, hi]``."""
    zf, bf = params.scale_frac, params.bilin_frac
    i = np.arange(n, dtype=np.int64)
    u = (int(c) << zf) + (i - n // 2) * int(z)
    x0 = u >> zf
    fx = (u >> (zf - bf)) & ((1 << bf) - 1)
    return np.clip(x0, lo, hi), np.clip(x0 + 1, lo, hi), fx


def bilinear(a, b, c, d, fx, fy, params):
    """Bilinear mean of the four corner arrays (``a b`` the upper pair)."""
    bf = params.bilin_frac
    a, b, c, d = (np.asarray(v, dtype=np.int64) for v in (a, b, c, d))
    top = (a << bf) + (b - a) * fx
    bot = (c << bf) + (d - c) * fx
    return ((top << bf) + (bot - top) * fy + (1 << (2 * bf - 1))) >> (2 * bf)


def scaled_window(cells, cx, cy, z, w, h, bounds, params):
    """The ``h x w`` window at scale ``z`` centred on cell ``(cx, cy)``.

    Parameters
    ----------
    cells : callable
        ``cells(ys, xs)`` returns the cell values at the 1-D cell index
        arrays ``ys`` and ``xs`` (the outer grid), as integers.
    bounds : tuple
        ``(lo_x, hi_x, lo_y, hi_y)``: the inclusive cell ranges a sample may
        read (the frame's cells within the captured big window).
    """
    lx, hx, ly, hy = bounds
    xa, xb, fx = axis(cx, z, w, lx, hx, params)
    ya, yb, fy = axis(cy, z, h, ly, hy, params)
    return bilinear(*corners(cells, xa, xb, ya, yb), fx[None, :], fy[:, None], params)


def corners(cells, xa, xb, ya, yb):
    """The four corners ``(A, B, C, D)`` (each ``len(ya) x len(xa)``) of the
    samples whose columns are ``xa``/``xb`` and rows ``ya``/``yb``, from one
    read ``cells(ys, xs)`` of the outer grid of the cells they need."""
    xs = np.unique(np.concatenate([xa, xb]))
    ys = np.unique(np.concatenate([ya, yb]))
    grid = np.asarray(cells(ys, xs))
    ia, ib = np.searchsorted(xs, xa), np.searchsorted(xs, xb)
    ja, jb = np.searchsorted(ys, ya)[:, None], np.searchsorted(ys, yb)[:, None]
    return grid[ja, ia], grid[ja, ib], grid[jb, ia], grid[jb, ib]


def big_bounds(cap_cx, cap_cy, fcw, fch, params):
    """The cell ranges of :func:`scaled_window` for a big window captured
    around cell ``(cap_cx, cap_cy)`` of a frame of ``fcw x fch`` cells."""
    bx, by = int(cap_cx) - params.win_w, int(cap_cy) - params.win_h
    return (max(0, bx), min(fcw - 1, bx + params.big_w - 1),
            max(0, by), min(fch - 1, by + params.big_h - 1))


def step_product(v, step):
    """``v * step >> STEP_FRAC``: one scale step of ``v`` (floor)."""
    return (int(v) * int(step)) >> SCALE_STEP_FRAC


def candidates(z, step):
    """``(z_dn, z_up)``."""
    d = step_product(z, step)
    return int(z) - d, int(z) + d


def allowed(direction, zc, n, k, limit, params):
    """Whether the candidate ``zc`` one step in ``direction`` (-1, +1) may be
    tried: ``|n + direction| <= limit``, and the scale stays in range: up to
    ``ONE`` at ``k = decim_max`` (else the step doubles), down to ``ONE/4``
    at ``k = 0`` (else the step halves)."""
    o = one(params)
    if abs(int(n) + direction) > int(limit):
        return False
    if direction > 0:
        return k < params.decim_max or zc <= o
    return k > 0 or zc >= o >> 2


def choose(psrs, margin_q):
    """Index of the winner among ``psrs = [centre, down, up]`` (None for a
    candidate not tried): a candidate beats the centre with ``psr > centre +
    margin``, the up one beats the down one with a larger PSR. Integers
    (the PL's PSR words) or floats (the float reference's PSR) alike."""
    best, bar = 0, psrs[0] + margin_q
    for i in (1, 2):
        if psrs[i] is not None and psrs[i] > bar:
            best, bar = i, psrs[i]
    return best


def scaled_coordinate(c, k, d, sub, z, params):
    """:func:`rtl.position_model.new_coordinate` with the displacement in
    window samples of ``z`` cells: ``t = round(((d << F) + sub) * z / ONE)``
    cells in Q.F (half up), then as there. At ``z = ONE`` it is exactly
    ``new_coordinate``."""
    f, zf = params.subpix_frac, params.scale_frac
    t = ((((int(d) << f) + int(sub)) * int(z) + (1 << (zf - 1))) >> zf) << k
    mid = ((1 << k) - 1) << (f - 1)
    return ((int(c) >> k) << k) + ((t + mid + (1 << (f - 1))) >> f)


def renormalise(z, k, params):
    """``(z, k)`` with ``z`` back in ``(ONE/2, ONE]`` where the step allows."""
    o = one(params)
    if z > o and k < params.decim_max:
        return int(z) >> 1, k + 1
    if z < o >> 1 and k > 0:
        return int(z) << 1, k - 1
    return int(z), k


def size_after(size_q, direction, step):
    """The box size (``Q.size_frac`` pixels, each axis) after a scale step
    in ``direction`` (-1, 0, +1), saturated to the SIZE field."""
    top = (1 << SIZE_WIDTH) - 1
    return tuple(max(0, min(top, int(v) + direction * step_product(v, step))) for v in size_q)


def reported_size(size_q, step, size):
    """The box size a tracker reports: ``SIZE`` (``size_q``, Q.SIZE_FRAC
    pixels) with the scale search on (``step != 0``), else the initial
    box's ``size``."""
    if not step:
        return size
    return tuple(v / (1 << SIZE_FRAC) for v in size_q)
