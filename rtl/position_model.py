# SPDX-License-Identifier: BSD-2-Clause
"""Bit-exact model of the core's position arithmetic at a sampling step.

Positions stay in full-resolution frame pixels everywhere outside the core.
At step ``s = 2**k`` the core works on cells (:mod:`rtl.stream.decim_model`):
the window is centred on the cell ``u = cx >> k``, whose middle is
``(u << k) + (s - 1) / 2``. A peak at the wrapped displacement ``dx`` cells
with the sub-pixel offset ``sx`` (``2**-F`` cells, ``F = subpix_frac``)
moves the centre to::

    t   = ((dx << F) + sx) << k                 # full-resolution pixels, Q.F
    mid = (s - 1) << (F - 1)                    # (s - 1) / 2 in Q.F
    nx  = (u << k) + ((t + mid + 2**(F-1)) >> F)         # floor shift

then clamped into the frame as before. At ``k = 0`` this is ``cx + dx`` plus
the rounded sub-pixel offset. The middle must be exact: a centre biased by
half a pixel (``s >> 1``) is re-learnt by every update and drifts (Car4 at
``k = 1`` walked 50 px off in 600 frames).

The step must leave at least one whole cell in the frame: while idle the
core lowers ``k`` until ``fw >> k`` and ``fh >> k`` are both non-zero, with
``FLAGS.pos_clamped`` (:func:`fit_decim`).
"""

__all__ = ["new_coordinate", "fit_decim", "clamp_decim", "coast_coordinate", "velocity_update"]


def new_coordinate(c, k, d, sub, frac):
    """The new full-resolution coordinate from the old ``c``, displacement
    ``d`` cells and sub-pixel offset ``sub`` (before the frame clamp)."""
    s = 1 << k
    t = ((int(d) << frac) + int(sub)) << k
    mid = (s - 1) << (frac - 1)
    return ((int(c) >> k) << k) + ((t + mid + (1 << (frac - 1))) >> frac)


def clamp_decim(k, decim_max):
    """A requested step (``INIT_POS.decim``, any 3-bit value) as the core
    takes it: values above ``decim_max`` are ``decim_max``."""
    return min(int(k), decim_max)


def fit_decim(k, fw, fh):
    """The largest step ``<= k`` with a whole cell in a ``fw x fh`` frame."""
    while k > 0 and ((fw >> k) == 0 or (fh >> k) == 0):
        k -= 1
    return k


def coast_coordinate(c, v, frac):
    """A coasting frame's coordinate (before the frame clamp): ``c`` plus
    the velocity ``v`` (Q.frac pixels a frame) rounded half up."""
    return int(c) + ((int(v) + (1 << (frac - 1))) >> frac)


def velocity_update(v, moved, rate, frac, rate_bits, width):
    """The smoothed velocity after a frame that moved ``moved`` pixels
    (not coasting): ``v + ((moved << frac) - v) * rate >> rate_bits`` (floor
    shift), saturated to ``width`` signed bits.

    ``rate`` is ``COAST.rate`` in ``1/2**rate_bits``: 0 keeps ``v`` (and
    a velocity of 0 makes coasting a plain hold), ``2**rate_bits - 1``
    follows the last displacement almost at once.
    """
    top = (1 << (width - 1)) - 1
    nv = int(v) + ((((int(moved) << frac) - int(v)) * int(rate)) >> rate_bits)
    return max(-top - 1, min(top, nv))
