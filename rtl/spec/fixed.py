# SPDX-License-Identifier: BSD-2-Clause
"""Exact fixed-point primitives shared by every bit-exact model.

Two number representations are used:

* ``numpy.int64`` arrays, for paths whose every intermediate provably fits in
  63 bits (the FFT at up to 32-bit data with up to 30-bit twiddles, the
  preprocessing);
* ``numpy`` arrays of ``dtype=object`` holding Python ``int`` (arbitrary
  precision), for the 64-bit coefficient path, whose products reach 128 bits.

Every function here is exact: rounding happens only where a function says so,
in one of the modes of :data:`ROUNDING_MODES`, and the result is then
saturated, never wrapped.
"""

import numpy as np

__all__ = [
    "ROUNDING_MODES", "round_shift", "saturate", "sat_bounds", "to_object",
]

#: Rounding modes for a right shift by ``s`` bits.
#:
#: ``"trunc"``
#:     floor (an arithmetic shift; toward minus infinity).
#: ``"half_up"``
#:     add one half, then floor: ties go toward plus infinity.
#: ``"convergent"``
#:     round half to even: ties go to the even neighbour (no bias).
ROUNDING_MODES = ("trunc", "half_up", "convergent")


def _check_mode(mode):
    if mode not in ROUNDING_MODES:
        raise ValueError(f"rounding mode {mode!r} is not one of {ROUNDING_MODES}")


def round_shift(x, s, mode):
    """Divide by ``2**s`` and round in ``mode``.

    Parameters
    ----------
    x : int, numpy.ndarray of int64 or object
        Value(s) to scale. int64 inputs must leave one bit of headroom for the
        rounding constant (``|x| < 2**62``), which every caller guarantees.
    s : int
        Shift; ``s <= 0`` is an exact left shift by ``-s``.
    mode : str
        One of :data:`ROUNDING_MODES`.

    Returns
    -------
    Same kind as ``x``.
    """
    _check_mode(mode)
    if s <= 0:
        return x << (-s) if not isinstance(x, np.ndarray) else np.left_shift(x, -s)
    if mode == "trunc":
        return x >> s
    half = 1 << (s - 1)
    if mode == "half_up":
        return (x + half) >> s
    # convergent: floor((x + half) / 2**s), minus one where x sat exactly on a
    # tie and that result is odd.
    q = (x + half) >> s
    mask = (1 << s) - 1
    tie = (x & mask) == half
    if isinstance(x, np.ndarray):
        return q - (tie & ((q & 1) == 1)).astype(q.dtype if q.dtype != object else np.int64)
    return q - int(bool(tie) and (q & 1) == 1)


def sat_bounds(width, signed=True):
    """Return ``(lo, hi)`` of a ``width``-bit integer."""
    if signed:
        return -(1 << (width - 1)), (1 << (width - 1)) - 1
    return 0, (1 << width) - 1


def saturate(x, width, signed=True, symmetric=False):
    """Clamp ``x`` to a ``width``-bit range.

    Parameters
    ----------
    x : int or numpy.ndarray
    width : int
    signed : bool
    symmetric : bool
        For signed values, use ``[-(2**(w-1) - 1), 2**(w-1) - 1]`` so that
        negation can never overflow.

    Returns
    -------
    (clamped, overflow)
        ``overflow`` is a bool: whether any element was clamped.
    """
    lo, hi = sat_bounds(width, signed)
    if symmetric and signed:
        lo = -hi
    if isinstance(x, np.ndarray):
        over = bool(np.any(x > hi) or np.any(x < lo))
        if over:
            x = np.where(x > hi, hi, np.where(x < lo, lo, x))
            if x.dtype != object:
                x = x.astype(np.int64)
        return x, over
    if x > hi:
        return hi, True
    if x < lo:
        return lo, True
    return x, False


def to_object(x):
    """Return ``x`` as an object array of Python ints (exact arithmetic)."""
    a = np.asarray(x)
    out = np.empty(a.shape, dtype=object)
    out.flat[:] = [int(v) for v in a.flat]
    return out

