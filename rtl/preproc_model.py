# SPDX-License-Identifier: BSD-2-Clause
"""Bit-exact model of the window preprocessing (the executable spec).

For one ``win_h x win_w`` window of grey pixels ``p`` (``grey_bits`` wide:
uint8 for 8, uint16 for 10):

1. ``L = LUT[p]``, ``LUT[g] = round(ln(1 + g') * 2**log_frac)`` (unsigned,
   ``2**grey_bits`` entries), ``g' = g / 2**(grey_bits - 8)`` the grey in
   8-bit units: the LUT's output range, and so everything after it, is the
   same at every grey width (``log_width`` bits).
2. Statistics over the window (exact integers): ``S1 = sum(L)``,
   ``S2 = sum(L**2)``, ``V = N*S2 - S1**2`` (``N**2`` times the variance),
   ``mean = (S1 + N/2) >> log2(N)``, ``R = isqrt(V)`` (``N`` times the
   standard deviation, floored).
3. If ``R < N`` (standard deviation below one LUT step: a flat window), the
   window is all zeros. Otherwise ``inv = (N << inv_frac) // R``.
4. ``x = round((L - mean) * hann * inv / 2**(hann_bits + inv_frac - fft_frac))``
   in ``pre_rounding``, saturated to ``fft_width`` bits. By Cauchy-Schwarz
   ``|L - mean| / std <= sqrt(N - 1)``, so for windows up to 64x64 the
   result fits Q7.(fft_width-8) and saturation never acts.

The Hanning ROM holds one quadrant of ``round(outer(hanning(H), hanning(W)) *
2**hann_bits)`` and is read through folded addresses.
"""

import math

import numpy as np

from .spec.fixed import round_shift, saturate
from .stream.grey_model import check_grey

__all__ = ["log_lut", "hann_quadrant", "hann_table", "preprocess", "window_stats"]


def log_lut(params):
    """The log LUT, ``params.grey.lut_depth`` entries (int64).

    ``floor(ln(1 + g / 2**unit_shift) * 2**log_frac + 0.5)``; the division
    by a power of two is exact in float64, so the 8-bit table is
    ``ln(1 + g)`` exactly as before.
    """
    g = params.grey
    units = np.arange(g.lut_depth, dtype=np.float64) / float(1 << g.unit_shift)
    return np.floor(np.log1p(units) * float(1 << params.log_frac) + 0.5).astype(np.int64)


def hann_quadrant(params):
    """Hanning ROM contents: ``(win_h/2) x (win_w/2)`` unsigned words."""
    hy = np.hanning(params.win_h)[: params.win_h // 2]
    hx = np.hanning(params.win_w)[: params.win_w // 2]
    q = np.floor(np.outer(hy, hx) * float(1 << params.hann_bits) + 0.5).astype(np.int64)
    return np.minimum(q, (1 << params.hann_bits) - 1)


def hann_table(params):
    """The full 2-D window, read through the folded quadrant (int64)."""
    quad = hann_quadrant(params)
    j = np.arange(params.win_h)
    i = np.arange(params.win_w)
    fj = np.minimum(j, params.win_h - 1 - j)
    fi = np.minimum(i, params.win_w - 1 - i)
    return quad[np.ix_(fj, fi)]


def window_stats(L, params):
    """Exact statistics of a window of LUT values.

    Returns
    -------
    dict with ``S1``, ``S2``, ``V``, ``mean``, ``R``, ``inv`` (Python ints);
    ``inv`` is 0 for a flat window.
    """
    n = params.n_pixels
    sh = n.bit_length() - 1
    S1 = int(L.sum())
    S2 = int((L.astype(np.int64) ** 2).sum())
    V = n * S2 - S1 * S1
    R = math.isqrt(V)
    mean = (S1 + n // 2) >> sh
    inv = 0 if R < n else (n << params.inv_frac) // R
    return dict(S1=S1, S2=S2, V=V, mean=mean, R=R, inv=inv)


def preprocess(pixels, params, lut=None, hann=None):
    """Preprocess one window of grey pixels.

    Parameters
    ----------
    pixels : numpy.ndarray, shape (win_h, win_w)
        ``params.grey_bits``-bit grey: uint8 for 8, uint16 (at most 1023)
        for 10.
    params : FixedParams

    Returns
    -------
    x : numpy.ndarray of int64, shape (win_h, win_w)
        FFT input samples, Q7.(fft_width-8).
    stats : dict
        As :func:`window_stats`, plus ``overflow`` (bool).
    """
    check_grey(pixels, params.grey_bits, "pixels")
    if pixels.shape != (params.win_h, params.win_w):
        raise ValueError(f"pixels shape {pixels.shape} is not the window "
                         f"({params.win_h}, {params.win_w})")
    lut = log_lut(params) if lut is None else lut
    hann = hann_table(params) if hann is None else hann
    L = lut[pixels]
    st = window_stats(L, params)
    if st["inv"] == 0:
        st["overflow"] = False
        return np.zeros(pixels.shape, dtype=np.int64), st
    # |L - mean| <= sqrt(N) * std and inv ~ 2**inv_frac / std bound the
    # product by sqrt(N) * 2**(hann_bits + inv_frac): 2**60 for the defaults.
    # Other widths may exceed int64, so that case is formed in exact integers.
    t = (L - st["mean"]) * hann
    shift = params.hann_bits + params.inv_frac - params.fft_frac
    if t.dtype == np.int64 and int(np.abs(t).max()) * st["inv"] < (1 << 62):
        x = round_shift(t * st["inv"], shift, params.pre_rounding)
    else:
        from .spec.fixed import to_object
        x = round_shift(to_object(t) * st["inv"], shift, params.pre_rounding).astype(np.int64)
    x, over = saturate(x, params.fft_width)
    st["overflow"] = over
    return x, st
