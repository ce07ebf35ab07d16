# SPDX-License-Identifier: BSD-2-Clause
"""Bit-exact model of the peak search, the displacement and the PSR.

Peak: the largest response value; ties go to the first in raster order
(smallest row, then smallest column), as ``numpy.argmax`` of the flattened
map. The response is circular, so a peak at column ``px`` means a horizontal
displacement of ``px`` if ``px < W/2`` and ``px - W`` otherwise (rows alike).

PSR (peak-to-sidelobe ratio): the sidelobe is every value outside the
``e x e`` square (``e = psr_exclude``) centred on the peak, with circular
wrap. With ``n`` sidelobe values, ``T1`` their sum and ``T2`` the sum of their
squares (exact integers)::

    num = n * peak - T1          # n * (peak - mean)
    D   = n * T2 - T1 * T1       # n**2 * variance
    PSR = (num << psr_frac) // isqrt(D)

clamped to ``[0, 2**psr_width - 1]``; ``num <= 0`` gives 0 and ``D = 0`` with
``num > 0`` gives the maximum.
"""

import math

import numpy as np

__all__ = ["peak_model", "displacement", "psr_model", "exclusion_index", "subpixel_model",
           "subpixel"]


def peak_model(r):
    """``(py, px, peak)`` of a response map (int64 array)."""
    k = int(np.argmax(r))
    py, px = divmod(k, r.shape[1])
    return py, px, int(r[py, px])


def displacement(px, py, params):
    """Wrapped displacement ``(dx, dy)`` of a peak index."""
    dx = px if px < params.win_w // 2 else px - params.win_w
    dy = py if py < params.win_h // 2 else py - params.win_h
    return dx, dy


def exclusion_index(py, px, params):
    """Row and column indices of the excluded square (wrapped)."""
    h = params.psr_exclude // 2
    rows = (py + np.arange(-h, h + 1)) % params.win_h
    cols = (px + np.arange(-h, h + 1)) % params.win_w
    return rows, cols


def psr_model(r, py, px, params):
    """PSR of response ``r`` around its peak, in Q.psr_frac (Python int).

    Returns
    -------
    psr : int
    parts : dict
        ``n``, ``T1``, ``T2``, ``num``, ``D`` for inspection.
    """
    peak = int(r[py, px])
    rows, cols = exclusion_index(py, px, params)
    ro = r.astype(object)
    S1 = int(r.sum())
    S2 = int((ro * ro).sum())
    ex = r[np.ix_(rows, cols)].astype(object)
    E1 = int(ex.sum())
    E2 = int((ex * ex).sum())
    n = r.size - params.psr_exclude ** 2
    T1 = S1 - E1
    T2 = S2 - E2
    num = n * peak - T1
    D = n * T2 - T1 * T1
    top = (1 << params.psr_width) - 1
    if num <= 0:
        psr = 0
    elif D == 0:
        psr = top
    else:
        psr = min((num << params.psr_frac) // math.isqrt(D), top)
    return psr, dict(n=n, T1=T1, T2=T2, num=num, D=D, peak=peak)


def subpixel_model(a, b, c, frac):
    """Offset of a parabola's vertex through ``(-1, a), (0, b), (1, c)``,
    ``b`` the peak, in units of ``2**-frac`` window pixels.

    The vertex is at ``(c - a) / (2 d)`` with ``d = 2b - a - c``; since ``b``
    is the largest of the three, ``|c - a| <= d`` and the offset lies in
    ``[-1/2, 1/2]``. Rounded half away from zero through one unsigned
    division, as the PL computes it::

        q = ((|c - a| << frac) + d) // (2 d),   sign of (c - a)

    ``d <= 0`` (a flat top) gives 0. The result is in ``[-2**(frac-1),
    2**(frac-1)]``.
    """
    a, b, c = int(a), int(b), int(c)
    d = 2 * b - a - c
    n = c - a
    if d <= 0 or n == 0:
        return 0
    q = ((abs(n) << frac) + d) // (2 * d)
    return q if n > 0 else -q


def subpixel(r, py, px, params):
    """``(sx, sy)``: the sub-pixel offsets of the peak of response ``r`` at
    ``(py, px)`` along x and y, from its circular neighbours
    (:func:`subpixel_model`, ``params.subpix_frac`` fractional bits)."""
    h, w = r.shape
    b = r[py, px]
    sx = subpixel_model(r[py, (px - 1) % w], b, r[py, (px + 1) % w], params.subpix_frac)
    sy = subpixel_model(r[(py - 1) % h, px], b, r[(py + 1) % h, px], params.subpix_frac)
    return sx, sy
