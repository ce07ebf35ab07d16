# SPDX-License-Identifier: BSD-2-Clause
"""Rectangle outline overlay on the video beats, bit-exact to
:func:`rtl.stream.box_model.draw_box`.

The box parameters are latched on ``latch`` (the front end pulses it with
every accepted start of frame) and turned into the eight edges of the outer
and inner rectangles then, so the per-beat path is one signed comparison per
edge and lane followed by a multiplexer.
"""

from amaranth import C, Cat, Module, Mux, Signal, signed
from amaranth.lib import wiring
from amaranth.lib.wiring import In, Out

from ..spec.params import BOX_SIZE_WIDTH, X_WIDTH, Y_WIDTH, ilog2, is_pow2

__all__ = ["BoxOverlay"]


class BoxOverlay(wiring.Component):
    """Paint the pixels of a beat that lie on the box outline.

    Outer rectangle ``x in [x0, x0 + box_w)``, ``y in [y0, y0 + box_h)`` with
    ``x0 = box_x - box_w//2``, ``y0 = box_y - box_h//2``, minus the inner one
    shrunk by ``t = box_thick + 1`` on every side.

    Parameters
    ----------
    xb_width, y_width : int
        Widths of the beat index and line number.
    lanes : int
        Pixels per beat (power of two).

    Attributes
    ----------
    latch : In(1)
        Capture ``box_*`` this clock; the edges are used from the next clock.
    box_en, box_x, box_y, box_w, box_h, box_thick, box_colour : In
        Widths ``X_WIDTH``, ``Y_WIDTH`` and ``BOX_SIZE_WIDTH`` of
        :mod:`rtl.spec.params`; ``box_colour`` is R in ``[23:16]``, G in
        ``[15:8]``, B in ``[7:0]``.
    active : In(1)
        Draw on this beat (in sync); combined with the latched ``box_en``.
    xb, y : In
        Position of the beat.
    i_data : In(24 * lanes)
        Pixels in UG934 order (G, B, R from bit 0).
    o_data : Out(24 * lanes)
        ``i_data`` with the outline pixels replaced (combinational).
    """

    def __init__(self, *, xb_width=10, y_width=12, lanes=4):
        if not is_pow2(lanes) or lanes > 8:
            raise ValueError(f"lanes={lanes!r} must be a power of two up to 8")
        for name, v in (("xb_width", xb_width), ("y_width", y_width)):
            if not isinstance(v, int) or isinstance(v, bool) or not 1 <= v <= 16:
                raise ValueError(f"{name}={v!r} must be an int in 1..16")
        self._lanes = lanes
        super().__init__({
            "latch": In(1),
            "box_en": In(1), "box_x": In(X_WIDTH), "box_y": In(Y_WIDTH),
            "box_w": In(BOX_SIZE_WIDTH), "box_h": In(BOX_SIZE_WIDTH),
            "box_thick": In(2), "box_colour": In(24),
            "active": In(1),
            "xb": In(xb_width), "y": In(y_width),
            "i_data": In(24 * lanes),
            "o_data": Out(24 * lanes),
        })

    def elaborate(self, platform):
        m = Module()
        n = self._lanes
        # the edges: a centre in the coordinate range plus up to half a box
        # on either side (a box size is no wider than a coordinate), and a sign
        sx = signed(max(X_WIDTH, BOX_SIZE_WIDTH) + 2)
        sy = signed(max(Y_WIDTH, BOX_SIZE_WIDTH) + 2)
        en = Signal()
        x0, x1, ix0, ix1 = (Signal(sx, name=k) for k in ("x0", "x1", "ix0", "ix1"))
        y0, y1, iy0, iy1 = (Signal(sy, name=k) for k in ("y0", "y1", "iy0", "iy1"))
        word = Signal(24)
        t = self.box_thick + 1
        lx0 = self.box_x - (self.box_w >> 1)
        ly0 = self.box_y - (self.box_h >> 1)
        lx1 = self.box_x + (self.box_w - (self.box_w >> 1))
        ly1 = self.box_y + (self.box_h - (self.box_h >> 1))
        with m.If(self.latch):
            c = self.box_colour
            m.d.sync += [
                en.eq(self.box_en),
                x0.eq(lx0), x1.eq(lx1), ix0.eq(lx0 + t), ix1.eq(lx1 - t),
                y0.eq(ly0), y1.eq(ly1), iy0.eq(ly0 + t), iy1.eq(ly1 - t),
                word.eq(Cat(c[8:16], c[0:8], c[16:24])),   # (R, G, B) to UG934 (G, B, R)
            ]
        yv = Signal(sy)
        m.d.comb += yv.eq(self.y)
        y_out = (yv >= y0) & (yv < y1)
        y_in = (yv >= iy0) & (yv < iy1)
        draw = self.active & en & y_out
        pix = []
        for p in range(n):
            xv = Signal(len(self.xb) + ilog2(n), name=f"x{p}")
            m.d.comb += xv.eq(Cat(C(p, ilog2(n)), self.xb))
            on = draw & (xv >= x0) & (xv < x1) & ~(y_in & (xv >= ix0) & (xv < ix1))
            pix.append(Mux(on, word, self.i_data[24 * p:24 * p + 24]))
        m.d.comb += self.o_data.eq(Cat(*pix))
        return m
