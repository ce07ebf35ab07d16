# SPDX-License-Identifier: BSD-2-Clause
"""Bit-exact model of the streaming radix-2^2 SDF FFT and of the 2-D transform.

This is the single source of truth for the FFT arithmetic: the Amaranth core
(``rtl/fft/r22sdf.py``), the 2-D transform (``rtl/fft/fft2d.py``) and the
system model all call these functions.

Structure (decimation in frequency, He & Torkelson's R2^2SDF)
-------------------------------------------------------------
For a block of ``M`` samples (``M = N`` at the start):

* ``BF2I``: butterfly of samples ``p`` and ``p + M/2``; the sum goes to ``p``,
  the difference to ``p + M/2``.
* ``BF2II``: butterfly of ``p`` and ``p + M/4`` inside each half; in the second
  half the lower input is first multiplied by ``-j`` (``+j`` for the inverse).
  The multiplication by ``-j`` is folded into the adders, so it is exact.
* if ``M > 4``: the twiddle multiplier. Position ``p = M/2*k1 + M/4*k2 + n3``
  is multiplied by ``W_M^(n3*(k1 + 2*k2))`` (conjugated for the inverse).
* recurse into blocks of ``M/4``. When ``log2 N`` is odd, a last ``BF2I``
  stage on blocks of 2 finishes.

Arithmetic
----------
* Every butterfly output is ``round_shift(a +- b, s, rounding)`` with ``s``
  from the per-stage scaling schedule (one entry per butterfly stage), then
  saturated to ``width`` bits. With ``s = 1`` only the extreme difference
  ``(2**(w-1) - 1) - (-2**(w-1))`` (or a sum with a negated ``-2**(w-1)``
  in BF2II), rounded upward, can overflow.
* Twiddles are ``round(cos, sin * 2**(tw-2))`` (``floor(x + 0.5)``), so +1 is
  exact. A product is ``round_shift(a*c - b*d, tw-2, rounding)`` with the two
  partial products summed exactly first, then saturated.
* The output is in bit-reversed order: position ``p`` holds ``X[bitrev(p)]``.
"""

import numpy as np

from ..spec.fixed import round_shift, saturate

__all__ = ["bitrev", "twiddle_table", "stage_plan", "fft1d", "fft2d"]


def bitrev(n):
    """Bit-reversal permutation of ``range(n)`` (``n`` a power of two)."""
    bits = n.bit_length() - 1
    idx = np.arange(n)
    out = np.zeros(n, dtype=np.int64)
    for b in range(bits):
        out |= ((idx >> b) & 1) << (bits - 1 - b)
    return out


def twiddle_table(n, twiddle_width):
    """Quantised ``W_n^k = exp(-2*pi*j*k/n)`` for ``k`` in ``range(n)``.

    Returns
    -------
    (c, d) : int64 arrays, ``W = (c + j*d) / 2**(twiddle_width - 2)``.
    """
    k = np.arange(n)
    scale = float(1 << (twiddle_width - 2))
    c = np.floor(np.cos(2 * np.pi * k / n) * scale + 0.5).astype(np.int64)
    d = np.floor(-np.sin(2 * np.pi * k / n) * scale + 0.5).astype(np.int64)
    return c, d


def stage_plan(n):
    """The stage sequence of an ``n``-point core.

    Returns
    -------
    list of tuples
        ``("bf2i", M)``, ``("bf2ii", M)`` or ``("tw", M)``, in pipeline order.
        Butterfly stages number ``log2 n``; twiddle stages sit between pairs.
    """
    plan = []
    m = n
    while m >= 4:
        plan.append(("bf2i", m))
        plan.append(("bf2ii", m))
        if m > 4:
            plan.append(("tw", m))
        m //= 4
    if m == 2:
        plan.append(("bf2i", 2))
    return plan


def _finish(v, s, width, rounding):
    v = round_shift(v, s, rounding)
    return saturate(v, width)


def fft1d(re, im, n, *, width, twiddle_width, scaling, rounding, inverse=False):
    """Transform the last axis of ``re + j*im``.

    Parameters
    ----------
    re, im : array_like of int
        Shape ``(..., n)``, each value within ``width`` signed bits.
    n : int
        Transform size, a power of two >= 4.
    width, twiddle_width : int
    scaling : sequence of int
        Right shift (0 or 1) of each of the ``log2 n`` butterfly stages.
    rounding : str
    inverse : bool
        Use ``W^-1`` (and ``+j`` in BF2II).

    Returns
    -------
    re, im : int64 arrays in bit-reversed order
    overflow : bool
        Whether any stage saturated.
    """
    x = np.array(re, dtype=np.int64)
    y = np.array(im, dtype=np.int64)
    if x.shape[-1] != n or y.shape != x.shape:
        raise ValueError(f"input shape {x.shape} / {y.shape} does not end in n={n}")
    lo, hi = -(1 << (width - 1)), (1 << (width - 1)) - 1
    if x.size and (x.min() < lo or x.max() > hi or y.min() < lo or y.max() > hi):
        raise ValueError(f"input exceeds {width}-bit signed range")
    lead = x.shape[:-1]
    c_all, d_all = twiddle_table(n, twiddle_width)
    if inverse:
        d_all = -d_all
    tf = twiddle_width - 2
    over = False
    stage = 0
    for kind, m in stage_plan(n):
        if kind == "bf2i":
            s = scaling[stage]
            stage += 1
            xr = x.reshape(lead + (n // m, 2, m // 2))
            yr = y.reshape(lead + (n // m, 2, m // 2))
            a_r, b_r = xr[..., 0, :], xr[..., 1, :]
            a_i, b_i = yr[..., 0, :], yr[..., 1, :]
            s0r, o1 = _finish(a_r + b_r, s, width, rounding)
            d0r, o2 = _finish(a_r - b_r, s, width, rounding)
            s0i, o3 = _finish(a_i + b_i, s, width, rounding)
            d0i, o4 = _finish(a_i - b_i, s, width, rounding)
            over |= o1 | o2 | o3 | o4
            x = np.stack([s0r, d0r], axis=-2).reshape(x.shape)
            y = np.stack([s0i, d0i], axis=-2).reshape(y.shape)
        elif kind == "bf2ii":
            s = scaling[stage]
            stage += 1
            xr = x.reshape(lead + (n // m, 2, 2, m // 4))
            yr = y.reshape(lead + (n // m, 2, 2, m // 4))
            ur, vr = xr[..., :, 0, :], xr[..., :, 1, :]
            ui, vi = yr[..., :, 0, :], yr[..., :, 1, :]
            # Lower input of the second half is multiplied by -j (inverse: +j):
            # -j*(vr + j vi) = vi - j vr.
            sign = -1 if inverse else 1
            wr = vr.copy()
            wi = vi.copy()
            wr[..., 1, :] = sign * vi[..., 1, :]
            wi[..., 1, :] = -sign * vr[..., 1, :]
            sr, o1 = _finish(ur + wr, s, width, rounding)
            dr, o2 = _finish(ur - wr, s, width, rounding)
            si, o3 = _finish(ui + wi, s, width, rounding)
            di, o4 = _finish(ui - wi, s, width, rounding)
            over |= o1 | o2 | o3 | o4
            x = np.stack([sr, dr], axis=-2).reshape(x.shape)
            y = np.stack([si, di], axis=-2).reshape(y.shape)
        else:  # twiddle stage
            q = m // 4
            n3 = np.arange(q)
            kk = np.array([0, 2, 1, 3])  # k1 + 2*k2 for (k1, k2) = (0,0),(0,1),(1,0),(1,1)
            # positions inside the block: k1 major, then k2, then n3
            e = np.outer(kk, n3).reshape(-1) % m
            idx = e * (n // m)
            c = c_all[idx]
            d = d_all[idx]
            xr = x.reshape(lead + (n // m, m))
            yr = y.reshape(lead + (n // m, m))
            pr, o1 = _finish(xr * c - yr * d, tf, width, rounding)
            pi, o2 = _finish(xr * d + yr * c, tf, width, rounding)
            over |= o1 | o2
            x = pr.reshape(x.shape)
            y = pi.reshape(y.shape)
    return x, y, bool(over)


def fft2d(re, im, params, inverse=False):
    """2-D transform of a ``win_h x win_w`` block in natural order.

    Rows first (``win_w``-point, ``params.row_scaling``), then columns
    (``win_h``-point, ``params.col_scaling``); each 1-D output is written back
    at its bit-reversed address, so input and output are in natural order.
    The inverse uses the same order and schedules with conjugated twiddles.

    Returns
    -------
    re, im : int64 arrays (win_h, win_w)
    overflow : bool
    """
    W, H = params.win_w, params.win_h
    kw = dict(width=params.fft_width, twiddle_width=params.twiddle_width,
              rounding=params.fft_rounding, inverse=inverse)
    x, y, o1 = fft1d(re, im, W, scaling=params.row_scaling, **kw)
    br = bitrev(W)
    x, y = x[:, br], y[:, br]
    x, y, o2 = fft1d(x.T, y.T, H, scaling=params.col_scaling, **kw)
    bc = bitrev(H)
    x, y = x[:, bc].T, y[:, bc].T
    return np.ascontiguousarray(x), np.ascontiguousarray(y), o1 | o2
