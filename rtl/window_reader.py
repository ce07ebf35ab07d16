# SPDX-License-Identifier: BSD-2-Clause
"""Reads a window (or the patch) back from the big-window buffer at a scale
``z``, bilinearly interpolated, one pixel per clock, in raster order.

Sample ``(i, j)`` of a ``w x h`` window centred on cell ``(cx, cy)`` is
:func:`rtl.scale_model.scaled_window`: the cells ``x0 = u >> F`` and
``x0 + 1`` of ``u = (cx << F) + (i - w/2) * z`` (and the same along y),
clamped into ``[max(0, bx), min(fw - 1, bx + big_w - 1)]`` (the frame's cells
inside the big window), weighted by the top ``bilin_frac`` fraction bits of
``u``. At ``z = ONE`` the weights are 0 and this is
:func:`rtl.stream.window_model.extract_window` exactly: the windows the
tracker reads at that scale lie inside the big window, so its clamp is then
the frame's.

The buffer is four banks, bank ``(row & 1) << 1 | (col & 1)`` holding cell
``(row, col)`` of the big window (``row = (y - by) mod big_h``, ``col = (x -
bx) mod big_w``) at ``Cat(col >> 1, row >> 1)``: the two columns (rows) of a
sample differ by one, so have different parities unless clamped to the same
cell, and the four corners are read in the same clock.

Pipeline: issue (the sample's ``u``) -> clamp and bank addresses (registered)
-> the banks (one clock) -> the horizontal lerps (registered) -> the vertical
lerp (registered) -> the output FIFO.
"""

from amaranth import Cat, Module, Mux, Signal, signed
from amaranth.lib import fifo, stream, wiring
from amaranth.lib.wiring import In, Out

from .preproc import pixel_layout
from .scale_model import scaled_window
from .spec.params import COORD_WIDTH, X_WIDTH, Y_WIDTH, FixedParams, ilog2

__all__ = ["WindowReader", "model", "COORD", "FW_WIDTH", "FH_WIDTH", "N_BANKS"]

model = scaled_window

#: Width of signed frame coordinates: any column or row of the largest frame
#: the front end accepts, and a window's reach beyond its edges.
COORD = COORD_WIDTH
#: Widths of the frame size operands: one bit above the frame size fields
#: (``X_WIDTH``/``Y_WIDTH``), that bit always 0. Kept so as not to change
#: the netlist.
FW_WIDTH, FH_WIDTH = X_WIDTH + 1, Y_WIDTH + 1
#: Banks of the big-window buffer (row parity, column parity).
N_BANKS = 4
#: Registers between an issued sample and the FIFO's write port: the
#: address stage, the banks' read, the two lerps.
_STAGES = 4


def _const_mul(x, k):
    """``x * k`` for a constant ``k >= 0`` as a sum of shifts (no DSP)."""
    terms = [x << j for j in range(k.bit_length()) if (k >> j) & 1]
    return sum(terms[1:], terms[0]) if terms else 0


def _weight_mul(x, w):
    """``x * w`` for a few-bit unsigned ``w`` as a sum of
    ``Mux(w[j], x << j, 0)``: adders, so that Yosys infers no DSP."""
    terms = [Mux(w[j], x << j, 0) for j in range(len(w))]
    return sum(terms[1:], terms[0])


class WindowReader(wiring.Component):
    """Window read-back at a scale.

    Parameters
    ----------
    params : FixedParams, optional
        Defaults to ``FixedParams()``.

    Notes
    -----
    ``start`` samples ``cx, cy, z, bx, by, fw, fh`` and ``patch`` (read the
    ``patch_w x patch_h`` patch instead of the window; the core reads it at
    ``z = ONE``). ``z`` is unsigned ``Q.scale_frac`` (``scale_frac + 2``
    bits, below 4 cells). ``fw`` and ``fh`` must be non-zero (the clamp
    ``fw - 1`` would wrap): the core captures, and so starts the reader, only
    for frames of known size. ``busy`` falls when the last sample is issued;
    a new ``start`` may follow at once, its pixels queue behind the
    earlier ones. ``mem_en`` reads all four banks at ``mem_addr0..3``; their
    ``mem_data0..3`` are due the next clock.
    """

    def __init__(self, params=None):
        if params is None:
            params = FixedParams()
        if not isinstance(params, FixedParams):
            raise TypeError(f"params={params!r} must be a FixedParams")
        self.params = p = params
        depth = p.big_w * p.big_h // N_BANKS
        ports = {
            "start": In(1), "patch": In(1), "busy": Out(1),
            "cx": In(signed(COORD)), "cy": In(signed(COORD)),
            "z": In(p.scale_frac + 2),
            "bx": In(signed(COORD)), "by": In(signed(COORD)),
            "fw": In(FW_WIDTH), "fh": In(FH_WIDTH),
            "mem_en": Out(1),
        }
        for b in range(N_BANKS):
            ports[f"mem_addr{b}"] = Out(range(depth))
            ports[f"mem_data{b}"] = In(p.grey_bits)
        ports["o"] = Out(stream.Signature(pixel_layout(p)))
        super().__init__(ports)

    @property
    def latency(self):
        """Clocks from ``start`` to the first ``o.valid`` (``o.ready`` high);
        then one pixel a clock."""
        return _STAGES + 2

    def elaborate(self, platform):
        m = Module()
        p = self.params
        W, H = p.win_w, p.win_h
        F, B, gb = p.scale_frac, p.bilin_frac, p.grey_bits
        lbw, lbh = ilog2(p.big_w), ilog2(p.big_h)
        wmax, hmax = max(p.patch_w, W), max(p.patch_h, H)
        # u = (c << F) + (i - n/2) * z: a coordinate plus at most n/2 steps
        # of under 4 cells, one bit for the sum and the sign
        uw = max(COORD, (max(wmax, hmax) * 2).bit_length() + 1) + 1 + F

        w = Signal(range(wmax + 1))
        h = Signal(range(hmax + 1))
        i = Signal(range(wmax + 1))
        j = Signal(range(hmax + 1))
        z = Signal(p.scale_frac + 2)
        ux0 = Signal(signed(uw))        # u of column 0, reloaded every row
        ux = Signal(signed(uw))
        uy = Signal(signed(uw))
        bx = Signal(signed(COORD))
        by = Signal(signed(COORD))
        # the inclusive cell ranges: the frame's cells inside the big window
        lo_x, hi_x = Signal(signed(COORD + 1)), Signal(signed(COORD + 1))
        lo_y, hi_y = Signal(signed(COORD + 1)), Signal(signed(COORD + 1))

        # a pixel and its first/last tag
        q = fifo.SyncFIFO(width=gb + 2, depth=8)
        m.submodules.q = q
        valid = [Signal(name=f"v{k}") for k in range(_STAGES)]
        # An issued sample reaches the write port _STAGES clocks later, the
        # ones in flight earlier: room for all of them in the FIFO even if
        # nothing is read meanwhile, so back-pressure never drops a pixel.
        space = (q.level + sum(valid)) < q.depth
        issue = Signal()
        m.d.comb += issue.eq(self.busy & space)

        with m.If(self.start):
            pw = Mux(self.patch, p.patch_w, W)
            ph = Mux(self.patch, p.patch_h, H)
            zi = self.z
            # (n/2) * z of both sizes, constants: shifts, not a multiplier
            hx = Mux(self.patch, _const_mul(zi, p.patch_w // 2), _const_mul(zi, W // 2))
            hy = Mux(self.patch, _const_mul(zi, p.patch_h // 2), _const_mul(zi, H // 2))
            u0x = (self.cx << F) - hx
            m.d.sync += [
                w.eq(pw), h.eq(ph), z.eq(zi),
                ux0.eq(u0x), ux.eq(u0x), uy.eq((self.cy << F) - hy),
                bx.eq(self.bx), by.eq(self.by),
                lo_x.eq(Mux(self.bx < 0, 0, self.bx)),
                hi_x.eq(Mux(self.bx + (p.big_w - 1) < self.fw - 1,
                            self.bx + (p.big_w - 1), self.fw - 1)),
                lo_y.eq(Mux(self.by < 0, 0, self.by)),
                hi_y.eq(Mux(self.by + (p.big_h - 1) < self.fh - 1,
                            self.by + (p.big_h - 1), self.fh - 1)),
                i.eq(0), j.eq(0), self.busy.eq(1),
            ]
        with m.Elif(issue):
            with m.If(i == w - 1):
                m.d.sync += [i.eq(0), ux.eq(ux0), j.eq(j + 1), uy.eq(uy + z)]
                with m.If(j == h - 1):
                    m.d.sync += self.busy.eq(0)
            with m.Else():
                m.d.sync += [i.eq(i + 1), ux.eq(ux + z)]

        def clamp(v, lo, hi):
            # np.clip's order (max, then min), as the model
            v = Mux(v < lo, lo, v)
            return Mux(v > hi, hi, v)

        # -- stage 1: clamped cells as big-window columns/rows, weights --
        ca, cb = Signal(lbw), Signal(lbw)
        ra, rb = Signal(lbh), Signal(lbh)
        fx1, fy1, tag1 = Signal(B), Signal(B), Signal(2)
        x0, y0 = ux >> F, uy >> F
        m.d.sync += [
            # the wrap into the buffer, as the capture writes it
            ca.eq((clamp(x0, lo_x, hi_x) - bx)[:lbw]),
            cb.eq((clamp(x0 + 1, lo_x, hi_x) - bx)[:lbw]),
            ra.eq((clamp(y0, lo_y, hi_y) - by)[:lbh]),
            rb.eq((clamp(y0 + 1, lo_y, hi_y) - by)[:lbh]),
            fx1.eq(ux[F - B:F]), fy1.eq(uy[F - B:F]),
            tag1.eq(Cat((i == 0) & (j == 0), (i == w - 1) & (j == h - 1))),
            valid[0].eq(issue),
        ]

        # -- the banks: the even and the odd column (row) of the pair; if
        #    both cells are one, the other bank's read is unused --
        c_ev, c_od = Mux(ca[0], cb, ca)[1:], Mux(ca[0], ca, cb)[1:]
        r_ev, r_od = Mux(ra[0], rb, ra)[1:], Mux(ra[0], ra, rb)[1:]
        m.d.comb += [
            self.mem_en.eq(valid[0]),
            self.mem_addr0.eq(Cat(c_ev, r_ev)), self.mem_addr1.eq(Cat(c_od, r_ev)),
            self.mem_addr2.eq(Cat(c_ev, r_od)), self.mem_addr3.eq(Cat(c_od, r_od)),
        ]
        par2 = Signal(4)             # parities of ca, cb, ra, rb: route the data
        fx2, fy2, tag2 = Signal(B), Signal(B), Signal(2)
        m.d.sync += [par2.eq(Cat(ca[0], cb[0], ra[0], rb[0])), fx2.eq(fx1), fy2.eq(fy1),
                     tag2.eq(tag1), valid[1].eq(valid[0])]

        # -- stage 3: the horizontal lerps of the upper and lower pair --
        d = [self.mem_data0, self.mem_data1, self.mem_data2, self.mem_data3]

        def corner(xp, yp):
            return Mux(yp, Mux(xp, d[3], d[2]), Mux(xp, d[1], d[0]))

        def lerp(a, b, f):
            diff = Signal(signed(len(a) + 1))
            m.d.comb += diff.eq(b - a)
            return (a << B) + _weight_mul(diff, f)

        xpa, xpb, ypa, ypb = par2[0], par2[1], par2[2], par2[3]
        av, bv = Signal(gb), Signal(gb)
        cv, dv = Signal(gb), Signal(gb)
        m.d.comb += [av.eq(corner(xpa, ypa)), bv.eq(corner(xpb, ypa)),
                     cv.eq(corner(xpa, ypb)), dv.eq(corner(xpb, ypb))]
        # convex combinations of greys: gb + B bits, never negative
        top3, bot3 = Signal(gb + B), Signal(gb + B)
        fy3, tag3 = Signal(B), Signal(2)
        m.d.sync += [top3.eq(lerp(av, bv, fx2)), bot3.eq(lerp(cv, dv, fx2)),
                     fy3.eq(fy2), tag3.eq(tag2), valid[2].eq(valid[1])]

        # -- stage 4: the vertical lerp, rounded half up --
        v4, tag4 = Signal(gb), Signal(2)
        v = lerp(top3, bot3, fy3) + (1 << (2 * B - 1))
        m.d.sync += [v4.eq(v >> (2 * B)), tag4.eq(tag3), valid[3].eq(valid[2])]

        m.d.comb += [
            q.w_en.eq(valid[3]),
            q.w_data.eq(Cat(v4, tag4)),
            self.o.valid.eq(q.r_rdy),
            self.o.payload.grey.eq(q.r_data[:gb]),
            self.o.payload.first.eq(q.r_data[gb]),
            self.o.payload.last.eq(q.r_data[gb + 1]),
            q.r_en.eq(self.o.ready),
        ]
        return m
