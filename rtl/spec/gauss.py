# SPDX-License-Identifier: BSD-2-Clause
"""The desired response and its stored spectrum (the Gauss ROM).

The desired response ``g`` is a Gaussian of ``gauss_sigma`` pixels centred on
the window origin with circular wrap-around, so that a correlation peak at
index ``(0, 0)`` means "no displacement" and the displacement is read by
wrapping the peak index (``rtl/peak.py``). ``g`` is even, so its spectrum ``G``
is real and symmetric: ``G(u, v) = G(W-u, v) = G(u, H-v)``. The ROM holds one
quadrant, ``(win_h/2 + 1) x (win_w/2 + 1)`` unsigned words, and every other
entry is read through folded addresses (:func:`gauss_fold`).
"""

import numpy as np

__all__ = ["gauss_response", "gauss_spectrum", "gauss_dc", "gauss_quadrant", "gauss_fold",
           "gauss_table"]


def _circ(n):
    """Signed circular distance of each index from 0, in [-n/2, n/2)."""
    i = np.arange(n)
    return ((i + n // 2) % n) - n // 2


def gauss_response(params):
    """float64 ``g`` of shape (win_h, win_w), peak 1 at (0, 0)."""
    s = float(params.gauss_sigma)
    gy = np.exp(-(_circ(params.win_h) ** 2) / (2 * s * s))
    gx = np.exp(-(_circ(params.win_w) ** 2) / (2 * s * s))
    return np.outer(gy, gx)


def gauss_dc(params):
    """``G[0, 0] = sum(g)``, the largest entry of the spectrum."""
    return float(gauss_response(params).sum())


def gauss_spectrum(params):
    """float64 ``G_s = fft2(g) / 2**gauss_shift`` (real, every entry in [0, 1))."""
    g = gauss_response(params)
    return np.real(np.fft.fft2(g)) / float(1 << params.gauss_shift)


def gauss_quadrant(params):
    """ROM contents: ``round(G_s * 2**gauss_frac)`` for v <= H/2, u <= W/2 (int64)."""
    gs = gauss_spectrum(params)[: params.win_h // 2 + 1, : params.win_w // 2 + 1]
    q = np.floor(gs * float(1 << params.gauss_frac) + 0.5).astype(np.int64)
    return np.maximum(q, 0)


def gauss_fold(u, v, params):
    """Quadrant address of (u, v): ``(min(v, H-v), min(u, W-u))``."""
    u = np.asarray(u)
    v = np.asarray(v)
    return np.minimum(v, params.win_h - v), np.minimum(u, params.win_w - u)


def gauss_table(params, half=True):
    """G_s in fixed point over the half plane (``half=True``) or the full plane."""
    quad = gauss_quadrant(params)
    nu = params.half_w if half else params.win_w
    v, u = np.meshgrid(np.arange(params.win_h), np.arange(nu), indexing="ij")
    fv, fu = gauss_fold(u, v, params)
    return quad[fv, fu]
