# SPDX-License-Identifier: BSD-2-Clause
"""Frame and line tracking of an AXI4-Stream video input, with its error checks.

Works on accepted beats (``accept``) of 4 pixels. ``tuser`` marks the first
beat of a frame, ``tlast`` the last beat of every line. The per-beat outputs
are combinational functions of the registered state and the beat's
``tuser``/``tlast``: they describe the beat being accepted now.

Rules (``docs/stream.md`` has the full story, :mod:`rtl.stream.frontend_model`
the executable form):

* Every ``tuser`` beat starts a frame at ``(0, 0)``, in sync or not.
* Line 0 sets the frame's width (its ``tlast``); it must end within
  ``max_width``. Later lines must end exactly there.
* The expected height is that of the previous complete frame; it is unknown
  for the first frame after reset or any error, which then completes when the
  next ``tuser`` arrives at a line boundary (at most ``max_height`` lines).
* Any error drops sync until the next ``tuser``; a ``tuser`` in the middle of
  a frame counts as an error but starts the next frame at once.
"""

from amaranth import Module, Mux, Signal
from amaranth.lib import wiring
from amaranth.lib.wiring import In, Out

from ..spec.params import (BUILD_MAX_HEIGHT, BUILD_MAX_WIDTH, X_WIDTH, Y_WIDTH,
                           check_frame_limits)
from ..spec.regmap import FRAMING_ERRORS

__all__ = ["FrameTracker"]


class FrameTracker(wiring.Component):
    """Position counters and framing checks of a 4-pixel-per-beat video stream.

    Parameters
    ----------
    max_width : int
        Longest line in pixels, a multiple of 4 (8 to
        :data:`rtl.spec.params.MAX_FRAME_WIDTH`).
    max_height : int
        Most lines in a frame (1 to :data:`rtl.spec.params.MAX_FRAME_HEIGHT`).

    Attributes
    ----------
    accept, tuser, tlast : In(1)
        A beat is accepted this clock, with its flags.
    xb, y : Out
        Beat index in its line and line number of the accepted beat (``0, 0``
        on a ``tuser`` beat).
    in_frame : Out(1)
        The beat belongs to an in-sync frame and is not itself in error.
    sof : Out(1)
        ``accept & tuser``.
    abort : Out(1)
        The frame in progress before this beat is abandoned (framing error
        found at this beat).
    close : Out(1)
        This ``tuser`` ends the in-sync frame before it normally.
    h_known : Out(1)
        The height of this beat's frame is known (from the previous frame).
    last_line : Out(1)
        The beat is on the last line of a frame of known height.
    frame_end : Out(1)
        The beat completes a frame of known height (``tlast`` of its last line).
    complete_prev : Out(1)
        This ``tuser`` completes the previous frame, whose height was unknown.
    err_early_tlast, err_late_tlast, err_missing_sof, err_mid_sof : Out(1)
        One-beat error events (``err_<name>`` for every name of
        :data:`rtl.spec.regmap.FRAMING_ERRORS`).
    in_sync : Out(1)
        Registered: inside a frame (or between a complete frame and the next
        ``tuser``).
    frame_w : Out(X_WIDTH), frame_h : Out(Y_WIDTH)
        Registered: size of the last complete frame (widths of
        :mod:`rtl.spec.params`).
    size_w : Out(X_WIDTH), size_h : Out(Y_WIDTH)
        ``frame_w``, ``frame_h`` with a frame completed by this beat already
        counted: the ``tuser`` that ends the first frame after a reset makes
        its size known in that very beat, so a capture that starts on the
        new frame's line 0 can be asked for then, not a frame later.
    """

    def __init__(self, max_width=BUILD_MAX_WIDTH, max_height=BUILD_MAX_HEIGHT):
        check_frame_limits(max_width, max_height)
        self._max_wb = max_width // 4
        self._max_h = max_height
        super().__init__({
            "accept": In(1), "tuser": In(1), "tlast": In(1),
            "xb": Out(range(self._max_wb)), "y": Out(range(max_height + 1)),
            "in_frame": Out(1), "sof": Out(1), "abort": Out(1), "close": Out(1),
            "h_known": Out(1), "last_line": Out(1), "frame_end": Out(1),
            "complete_prev": Out(1),
            **{f"err_{name}": Out(1) for name in FRAMING_ERRORS},
            "in_sync": Out(1), "frame_w": Out(X_WIDTH), "frame_h": Out(Y_WIDTH),
            "size_w": Out(X_WIDTH), "size_h": Out(Y_WIDTH),
        })

    @property
    def max_beats(self):
        return self._max_wb

    def elaborate(self, platform):
        m = Module()
        max_wb, max_h = self._max_wb, self._max_h
        sync = self.in_sync
        xb = Signal(range(max_wb))
        y = Signal(range(max_h + 1))
        wb = Signal(range(max_wb + 1))        # beats a line, set by line 0
        h_known = Signal()
        h_exp = Signal(range(max_h + 1))
        acc, u, last = self.accept, self.tuser, self.tlast

        at_end = Signal()
        m.d.comb += at_end.eq(Mux(h_known, y == h_exp, y == max_h))
        good_sof = sync & (xb == 0) & (y != 0) & (at_end | ~h_known)
        m.d.comb += [
            self.sof.eq(acc & u),
            self.close.eq(acc & u & good_sof),
            self.complete_prev.eq(acc & u & good_sof & ~h_known),
            self.err_mid_sof.eq(acc & u & sync & ~good_sof),
            self.err_missing_sof.eq(acc & ~u & sync & at_end),
        ]
        # the beat as a position of a running frame
        run = Signal()
        bx = Signal.like(xb)
        by = Signal.like(y)
        m.d.comb += [
            run.eq(acc & (u | (sync & ~at_end))),
            bx.eq(Mux(u, 0, xb)),
            by.eq(Mux(u, 0, y)),
        ]
        line0 = by == 0
        m.d.comb += [
            self.err_late_tlast.eq(run & ~last & Mux(line0, bx == max_wb - 1, bx == wb - 1)),
            self.err_early_tlast.eq(run & last & ~line0 & (bx != wb - 1)),
        ]
        lerr = self.err_late_tlast | self.err_early_tlast
        hk = Signal()
        hexp = Signal.like(h_exp)
        m.d.comb += [
            hk.eq(Mux(u, self.close, h_known)),
            hexp.eq(Mux(self.complete_prev, y, h_exp)),
            self.in_frame.eq(run & ~lerr),
            self.abort.eq(self.err_mid_sof | self.err_missing_sof | (run & lerr)),
            self.xb.eq(bx), self.y.eq(by),
            self.h_known.eq(hk),
            self.last_line.eq(self.in_frame & hk & (by + 1 == hexp)),
            self.frame_end.eq(self.in_frame & last & hk & (by + 1 == hexp)),
        ]

        with m.If(self.complete_prev):
            m.d.sync += [h_exp.eq(y), h_known.eq(1), self.frame_w.eq(wb << 2), self.frame_h.eq(y)]
        with m.If(self.err_mid_sof | self.err_missing_sof):
            m.d.sync += h_known.eq(0)
        with m.If(self.err_missing_sof):
            m.d.sync += sync.eq(0)
        with m.If(run):
            m.d.sync += sync.eq(1)
            with m.If(lerr):
                m.d.sync += [sync.eq(0), h_known.eq(0)]
            with m.Elif(last):
                m.d.sync += [xb.eq(0), y.eq(by + 1)]
                with m.If(line0):
                    m.d.sync += wb.eq(bx + 1)
            with m.Else():
                m.d.sync += [xb.eq(bx + 1), y.eq(by)]
        end_w = Mux(line0, bx + 1, wb) << 2
        with m.If(self.frame_end):
            m.d.sync += [self.frame_w.eq(end_w), self.frame_h.eq(by + 1)]
        m.d.comb += [
            self.size_w.eq(Mux(self.complete_prev, wb << 2,
                               Mux(self.frame_end, end_w, self.frame_w))),
            self.size_h.eq(Mux(self.complete_prev, y, Mux(self.frame_end, by + 1, self.frame_h))),
        ]
        return m
