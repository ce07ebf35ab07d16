# SPDX-License-Identifier: BSD-2-Clause
"""Bit-exact model of the filter update and of the division ``Hc = A / (B + reg)``.

Update (eqs. 6-7, eta = 2**-eta_shift, done by shifts), per half-plane entry::

    TA = G * conj(F)   converted exactly to Q.coef_frac
    TB = F * conj(F)   (real)
    A' = sat(A - (A >> eta_shift) + (TA >> eta_shift))
    B' = sat(B - (B >> eta_shift) + (TB >> eta_shift))

``>>`` is an arithmetic (floor) shift. The conversion of ``TA`` and ``TB`` to
Q.coef_frac is a left shift, so it is exact, and for the defaults the
``>> eta_shift`` of ``TA``/``TB`` drops only zero bits.

Division, per component::

    D  = B + reg_q                  (exact, coef_width + 1 bits)
    Hc = 0                          if D <= 0 (flagged divide-by-zero)
    Hc = sign(A) * min(|A| << h_frac) // D, 2**(h_width-1) - 1)   otherwise

i.e. the quotient is truncated toward zero and saturated symmetrically.
"""

import numpy as np

from .spec.fixed import saturate, to_object

__all__ = ["update_model", "divide_model", "product_terms"]


def product_terms(fr, fi, g, params):
    """``TA`` (re, im) and ``TB`` in Q.coef_frac as object arrays."""
    a = to_object(fr)
    b = to_object(fi)
    gg = to_object(g)
    sa = params.coef_frac - params.gauss_frac - params.fft_frac
    sb = params.coef_frac - 2 * params.fft_frac
    ta_r = (gg * a) << sa
    ta_i = -((gg * b) << sa)
    tb = (a * a + b * b) << sb
    return ta_r, ta_i, tb


def update_model(a_re, a_im, b, fr, fi, g, params):
    """One running-average step over the half plane.

    Parameters
    ----------
    a_re, a_im, b : object arrays (win_h, win_w/2 + 1)
    fr, fi : int64 arrays (win_h, win_w/2 + 1), the new window's spectrum
    g : int64 array (win_h, win_w/2 + 1), Gaussian spectrum (``gauss_table``)

    Returns
    -------
    a_re, a_im, b : object arrays
    overflow : bool
    """
    e = params.eta_shift
    ta_r, ta_i, tb = product_terms(fr, fi, g, params)
    w = params.coef_width
    nr, o1 = saturate(a_re - (a_re >> e) + (ta_r >> e), w)
    ni, o2 = saturate(a_im - (a_im >> e) + (ta_i >> e), w)
    nb, o3 = saturate(b - (b >> e) + (tb >> e), w)
    return nr, ni, nb, o1 | o2 | o3


def _div(a, d, params):
    top = (1 << (params.h_width - 1)) - 1
    q = (abs(a) << params.h_frac) // d
    q = min(q, top)
    return -q if a < 0 else q


def divide_model(a_re, a_im, b, params):
    """``Hc = A / (B + reg)`` over the half plane.

    Returns
    -------
    hr, hi : object arrays
    div0 : bool
        Whether any denominator was <= 0 (those entries are 0).
    """
    hr = np.empty(b.shape, dtype=object)
    hi = np.empty(b.shape, dtype=object)
    div0 = False
    reg = params.reg_q
    for idx in np.ndindex(b.shape):
        d = int(b[idx]) + reg
        if d <= 0:
            hr[idx] = 0
            hi[idx] = 0
            div0 = True
            continue
        hr[idx] = _div(int(a_re[idx]), d, params)
        hi[idx] = _div(int(a_im[idx]), d, params)
    return hr, hi, div0
