# SPDX-License-Identifier: BSD-2-Clause
"""HDL counterparts of ``rtl/spec/fixed.py``: rounding shifts and saturation as
Amaranth expressions, bit-exact with the numpy functions of the same name."""

from amaranth.hdl import Mux, Signal, Value, signed

from .spec.fixed import ROUNDING_MODES, sat_bounds

__all__ = ["round_shift", "saturate"]


def round_shift(x, s, mode):
    """``x / 2**s`` rounded in ``mode`` (see :func:`rtl.spec.fixed.round_shift`).

    ``x`` is a signed value; the result is signed with ``len(x) - s + 1``
    bits, enough for the rounding carry.
    """
    if mode not in ROUNDING_MODES:
        raise ValueError(f"rounding mode {mode!r} is not one of {ROUNDING_MODES}")
    x = Value.cast(x)
    if s <= 0:
        return x << (-s)
    wide = x.as_signed() if not x.shape().signed else x
    if mode == "trunc":
        return wide >> s
    half = 1 << (s - 1)
    q = (wide + half) >> s
    if mode == "half_up":
        return q
    tie = x[:s] == half
    return q - (tie & q[0])


def saturate(m, x, width, name=None):
    """Clamp signed ``x`` to ``width`` bits.

    Overflow is read from the bits above the sign bit (all equal to the sign
    bit unless the value is out of range), which costs one LUT level instead
    of two magnitude comparators.

    Returns
    -------
    (value, overflow) : (Signal signed(width), Signal 1-bit), combinational.
    """
    lo, hi = sat_bounds(width)
    x = Value.cast(x)
    out = Signal(signed(width), name=(name + "_sat") if name else None)
    over = Signal(name=(name + "_ovf") if name else None)
    if len(x) <= width:
        m.d.comb += [out.eq(x), over.eq(0)]
        return out, over
    top = x[width - 1:]
    neg = x[-1]
    m.d.comb += [
        over.eq(~(top.all() | ~top.any())),
        out.eq(Mux(over, Mux(neg, lo, hi), x[:width])),
    ]
    return out, over
