# SPDX-License-Identifier: BSD-2-Clause
"""Bit-exact model of the correlation product ``P = F * Hc``.

``Hc = A / (B + reg)`` is the paper's ``H*`` (eq. 5); it is stored for the
Hermitian half plane ``u = 0 .. W/2`` only, because the window is real. The
other half is read as ``Hc(u, v) = conj(Hc(W - u, (H - v) % H))``; ``Hc`` is
saturated symmetrically, so that negation is exact.

``P = round_shift(F * Hc, cmul_shift)`` per component (the two partial
products are summed exactly first), saturated to ``fft_width`` bits. The
products reach ``fft_width + h_width`` bits, beyond int64, so they are formed
in exact Python integers.
"""

import numpy as np

from .spec.fixed import round_shift, saturate, to_object

__all__ = ["expand_half", "half_index", "cmul_model"]


def half_index(params):
    """For every full-plane (v, u): the half-plane (v', u') it reads and
    whether it is conjugated."""
    W, H = params.win_w, params.win_h
    v, u = np.meshgrid(np.arange(H), np.arange(W), indexing="ij")
    conj = u > W // 2
    vh = np.where(conj, (H - v) % H, v)
    uh = np.where(conj, W - u, u)
    return vh, uh, conj


def expand_half(hr, hi, params):
    """Full-plane ``Hc`` from its half plane (object arrays in, object out)."""
    vh, uh, conj = half_index(params)
    fr = hr[vh, uh]
    fi = hi[vh, uh]
    fi = np.where(conj, -fi, fi)
    return fr, fi


def cmul_model(fr, fi, hr_half, hi_half, params):
    """Correlation product over the full plane.

    Parameters
    ----------
    fr, fi : int64 arrays (win_h, win_w)
        Window spectrum.
    hr_half, hi_half : object arrays (win_h, win_w/2 + 1)
        Stored filter.

    Returns
    -------
    pr, pi : int64 arrays (win_h, win_w)
    overflow : bool
    """
    hr, hi = expand_half(hr_half, hi_half, params)
    a = to_object(fr)
    b = to_object(fi)
    s = params.cmul_shift
    pr = round_shift(a * hr - b * hi, s, params.cmul_rounding)
    pi = round_shift(a * hi + b * hr, s, params.cmul_rounding)
    pr, o1 = saturate(pr, params.fft_width)
    pi, o2 = saturate(pi, params.fft_width)
    return pr.astype(np.int64), pi.astype(np.int64), o1 | o2
