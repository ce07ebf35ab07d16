# SPDX-License-Identifier: BSD-2-Clause
"""Reads a window (or the patch) back from the big-window buffer with
clamped coordinates, one pixel per clock, in raster order.

Pixel ``(i, j)`` of a ``w x h`` window centred at ``(cx, cy)`` is frame pixel
``(clamp(cx - w/2 + i, 0, fw-1), clamp(cy - h/2 + j, 0, fh-1))``, found in the
buffer at ``(y - by) * 2W + (x - bx)`` with ``(bx, by)`` the big window's
origin: exactly :func:`rtl.stream.window_model.extract_window`. Every window
the tracker reads (the tracking window, the update window at the new
position, the patch) lies inside the big window of its frame, so these
addresses always hold captured pixels.
"""

from amaranth import Cat, Module, Mux, Signal, signed
from amaranth.lib import fifo, stream, wiring
from amaranth.lib.wiring import In, Out

from .spec.params import COORD_WIDTH, X_WIDTH, Y_WIDTH, FixedParams, ilog2
from .preproc import pixel_layout
from .stream.window_model import extract_window

__all__ = ["WindowReader", "model", "COORD", "FW_WIDTH", "FH_WIDTH"]

model = extract_window

#: Width of signed frame coordinates: any column or row of the largest frame
#: the front end accepts, and a window's reach beyond its edges.
COORD = COORD_WIDTH
#: Widths of the frame size operands: one bit above the frame size fields
#: (``X_WIDTH``/``Y_WIDTH``), that bit always 0. Kept so as not to change
#: the netlist.
FW_WIDTH, FH_WIDTH = X_WIDTH + 1, Y_WIDTH + 1


class WindowReader(wiring.Component):
    """Window read-back.

    Parameters
    ----------
    params : FixedParams

    ``start`` samples ``cx, cy, bx, by, fw, fh`` and ``patch`` (read the
    ``patch_w x patch_h`` patch instead of the window). ``fw`` and ``fh``
    must be non-zero (the clamp ``fw - 1`` would wrap): the core captures,
    and so starts the reader, only for frames of known size.
    """

    def __init__(self, params=None):
        self.params = p = params or FixedParams()
        n = p.big_w * p.big_h
        super().__init__({
            "start": In(1), "patch": In(1), "busy": Out(1),
            "cx": In(signed(COORD)), "cy": In(signed(COORD)),
            "bx": In(signed(COORD)), "by": In(signed(COORD)),
            "fw": In(FW_WIDTH), "fh": In(FH_WIDTH),
            "mem_addr": Out(range(n)), "mem_en": Out(1), "mem_data": In(p.grey_bits),
            "o": Out(stream.Signature(pixel_layout(p))),
        })

    def elaborate(self, platform):
        m = Module()
        p = self.params
        W, H = p.win_w, p.win_h
        lbw = ilog2(p.big_w)
        w = Signal(range(max(p.patch_w, W) + 1))
        h = Signal(range(max(p.patch_h, H) + 1))
        x0 = Signal(signed(COORD))
        x = Signal(signed(COORD))
        y = Signal(signed(COORD))
        bx = Signal(signed(COORD))
        by = Signal(signed(COORD))
        fw = Signal(FW_WIDTH)
        fh = Signal(FH_WIDTH)
        i = Signal(range(max(p.patch_w, W) + 1))
        j = Signal(range(max(p.patch_h, H) + 1))

        gb = p.grey_bits
        # a pixel and its first/last tag
        q = fifo.SyncFIFO(width=gb + 2, depth=4)
        m.submodules.q = q
        inflight = Signal()
        tag = Signal(2)
        tag_d = Signal(2)
        space = (q.level + inflight) < q.depth - 1
        issue = Signal()
        m.d.comb += issue.eq(self.busy & space)

        with m.If(self.start):
            pw = Mux(self.patch, p.patch_w, W)
            ph = Mux(self.patch, p.patch_h, H)
            m.d.sync += [
                w.eq(pw), h.eq(ph),
                x0.eq(self.cx - (pw >> 1)), x.eq(self.cx - (pw >> 1)), y.eq(self.cy - (ph >> 1)),
                bx.eq(self.bx), by.eq(self.by), fw.eq(self.fw), fh.eq(self.fh),
                i.eq(0), j.eq(0), self.busy.eq(1),
            ]
        with m.Elif(issue):
            last_col = i == w - 1
            with m.If(last_col):
                m.d.sync += [i.eq(0), x.eq(x0), j.eq(j + 1), y.eq(y + 1)]
                with m.If(j == h - 1):
                    m.d.sync += self.busy.eq(0)
            with m.Else():
                m.d.sync += [i.eq(i + 1), x.eq(x + 1)]

        xc = Mux(x < 0, 0, Mux(x >= fw, fw - 1, x))
        yc = Mux(y < 0, 0, Mux(y >= fh, fh - 1, y))
        col = (xc - bx)[:lbw]
        row = (yc - by)[:ilog2(p.big_h)]
        m.d.comb += [
            tag.eq(Cat((i == 0) & (j == 0), (i == w - 1) & (j == h - 1))),
            self.mem_addr.eq(Cat(col, row)),
            self.mem_en.eq(issue),
            q.w_en.eq(inflight),
            q.w_data.eq(Cat(self.mem_data, tag_d)),
            self.o.valid.eq(q.r_rdy),
            self.o.payload.grey.eq(q.r_data[:gb]),
            self.o.payload.first.eq(q.r_data[gb]),
            self.o.payload.last.eq(q.r_data[gb + 1]),
            q.r_en.eq(self.o.ready),
        ]
        m.d.sync += [inflight.eq(issue), tag_d.eq(tag)]
        return m
