# SPDX-License-Identifier: BSD-2-Clause
"""Video front end of the PL: pass-through with box overlay, framing checks and
the big-window capture (paper section IV-B).

Data path (``docs/stream.md`` has the full description)::

    s_axis_video --+-- A: input register, FrameTracker (framing, errors)
                   |   B: WindowSelect + BoxOverlay + grey products
                   |   C: grey sum, capture bookkeeping
                   +-> SkidBuffer ---------------------------> m_axis_video
                   +-> FIFO of beats -> PixelSerializer (4 -> 1) -> big

Stages A to C advance together on one enable; the pipeline stops only when
the skid buffer is full (``m_axis_video.tready`` low) or when a beat must go
into a full FIFO (the ``big`` consumer is slow or lines are short). A stop
shows as ``s_axis_video.tready`` low; nothing is ever dropped.

The grey weights and the box controls are latched at every accepted
``tuser`` beat and apply to that whole frame: the box drawn on frame ``k``
shows whatever position the tracker had written before frame ``k`` began,
i.e. its result for frame ``k - 1`` (one frame of latency).

``pos_x``, ``pos_y`` and ``capture`` are taken as late as possible instead:
re-latched at the first beat of every line until the frame's capture is
decided at the big window's first in-frame row (captured from there, or not
at all). The tracker core then only has to finish frame ``k`` before frame
``k + 1``'s window begins, not before its start of frame (``docs/stream.md``,
"Controls and their latching").

``soft_reset`` (``COMMAND.soft_reset`` of the register file) resets the
capture only: the position and capture latches, the capture bookkeeping,
the capture flags of the beats in flight, the FIFO and the converter. The
video registers (stages A to C, the skid buffer), the box overlay, the
framing state and the counters carry on, so the video is never touched.
"""

from amaranth import Cat, Module, Mux, ResetSignal, Signal
from amaranth.hdl import ResetInserter
from amaranth.lib import data, fifo, stream, wiring
from amaranth.lib.wiring import In, Out

from ..interfaces import VideoStreamSignature
from ..spec.params import (BOX_SIZE_WIDTH, BUILD_MAX_HEIGHT, BUILD_MAX_WIDTH, GREY_WEIGHT_BITS,
                           X_WIDTH, Y_WIDTH, FixedParams, check_frame_limits, check_window,
                           grey_format)
from ..spec.regmap import ERROR_COUNTER_WIDTH, FRAMING_ERRORS
from .box import BoxOverlay
from .framing import FrameTracker
from .grey import GreyLanes
from .select import WindowSelect
from .skid import SkidBuffer
from .widthconv import PixelSerializer, big_layout, entry_layout

__all__ = ["VideoFrontEnd", "big_layout", "ERROR_PORTS"]

PPC = 4
#: Names of the error counter outputs: ``err_<name>`` for every framing
#: error of the register map.
ERROR_PORTS = tuple(f"err_{name}" for name in FRAMING_ERRORS)


class VideoFrontEnd(wiring.Component):
    """Pass the 4-pixel-per-clock video through, draw the box, capture the big
    window as grey pixels.

    Parameters
    ----------
    max_width : int
        Longest accepted line, a multiple of 4 from 8 to
        :data:`rtl.spec.params.MAX_FRAME_WIDTH`.
    max_height : int
        Most lines in a frame, 1 to :data:`rtl.spec.params.MAX_FRAME_HEIGHT`.
    win_w, win_h : int
        Tracking window, powers of two from 8 to 1024; the big window is
        ``2*win_w x 2*win_h``.
    grey_bits : int
        Width of the captured grey, 8 or 10 (``FixedParams.grey_bits``).

    Every column, row and size port is as wide as the largest frame the
    front end can be elaborated for needs (``X_WIDTH``, ``Y_WIDTH`` and
    ``BOX_SIZE_WIDTH`` of :mod:`rtl.spec.params`), whatever ``max_width``
    and ``max_height``.

    Attributes
    ----------
    s_axis_video : In(VideoStreamSignature(96))
        Video input, UG934 order: pixel ``p`` in ``[24p+23:24p]`` of
        ``tdata`` with G, B, R from bit 0; ``tuser`` = start of frame,
        ``tlast`` = end of line.
    m_axis_video : Out(VideoStreamSignature(96))
        Video output: the input with the box drawn, ``latency`` clocks later.
    grey_wr, grey_wg, grey_wb : In(8)
    box_en : In(1), box_x : In(X_WIDTH), box_y : In(Y_WIDTH)
    box_w, box_h : In(BOX_SIZE_WIDTH), box_thick : In(2), box_colour : In(24)
        Controls, latched at each accepted start of frame.
    pos_x : In(X_WIDTH), pos_y : In(Y_WIDTH), capture : In(1)
        Big-window centre and capture request, latched at the first beat of
        every line of a frame until the frame's capture decision (at the
        first line at or below ``max(pos_y - win_h, 0)``), then held until
        the next start of frame.
    clear_errors : In(1)
    soft_reset : In(1)
        Reset the capture state this clock (the big stream restarts clean,
        the consumer is reset with it); the video is not affected.
    big : Out(stream.Signature(big_layout(win_w, win_h, grey_bits)))
        In-frame pixels of the big window, one a clock, raster order.
    frame_w : Out(X_WIDTH), frame_h : Out(Y_WIDTH), frame_count : Out(32)
    sof, eof, big_done, big_abort, in_sync : Out(1)
    err_early_tlast, err_late_tlast, err_missing_sof, err_mid_sof : Out(16)
        :data:`ERROR_PORTS`, ``ERROR_COUNTER_WIDTH`` bits; saturating,
        cleared by ``clear_errors``.
    """

    def __init__(self, max_width=BUILD_MAX_WIDTH, max_height=BUILD_MAX_HEIGHT, win_w=64, win_h=64,
                 grey_bits=FixedParams.grey_bits):
        check_frame_limits(max_width, max_height, PPC)
        for name, v in (("win_w", win_w), ("win_h", win_h)):
            if not isinstance(v, int) or isinstance(v, bool):
                raise TypeError(f"{name}={v!r} must be an int")
            check_window(name, v)
        self._max_w, self._max_h = max_width, max_height
        self._w, self._h = win_w, win_h
        self._grey_bits = grey_format(grey_bits).bits
        wb = GREY_WEIGHT_BITS
        super().__init__({
            "s_axis_video": In(VideoStreamSignature(24 * PPC)),
            "m_axis_video": Out(VideoStreamSignature(24 * PPC)),
            "grey_wr": In(wb), "grey_wg": In(wb), "grey_wb": In(wb),
            "pos_x": In(X_WIDTH), "pos_y": In(Y_WIDTH), "capture": In(1),
            "box_en": In(1), "box_x": In(X_WIDTH), "box_y": In(Y_WIDTH),
            "box_w": In(BOX_SIZE_WIDTH), "box_h": In(BOX_SIZE_WIDTH),
            "box_thick": In(2), "box_colour": In(24),
            "clear_errors": In(1), "soft_reset": In(1),
            "big": Out(stream.Signature(big_layout(win_w, win_h, grey_bits))),
            "frame_w": Out(X_WIDTH), "frame_h": Out(Y_WIDTH), "frame_count": Out(32),
            "sof": Out(1), "eof": Out(1), "big_done": Out(1), "big_abort": Out(1),
            "in_sync": Out(1),
            **{name: Out(ERROR_COUNTER_WIDTH) for name in ERROR_PORTS},
        })

    @property
    def max_width(self):
        return self._max_w

    @property
    def max_height(self):
        return self._max_h

    @property
    def win_w(self):
        return self._w

    @property
    def win_h(self):
        return self._h

    @property
    def grey_bits(self):
        return self._grey_bits

    @property
    def latency(self):
        """Clocks from a beat's transfer on ``s_axis_video`` to its transfer on
        ``m_axis_video`` when nothing stalls: stages A, B, C and the skid
        buffer's output register."""
        return 3 + SkidBuffer.LATENCY

    @property
    def big_latency(self):
        """Clocks from the transfer of a beat on ``s_axis_video`` to its first
        big-window pixel on ``big`` when the FIFO and converter are idle:
        stages A to C, the FIFO (write, memory read, output register) and the
        converter."""
        return 3 + 2 + PixelSerializer.LATENCY

    @property
    def fifo_depth(self):
        """Entries of the beat FIFO.

        One big-window line of ``2*win_w`` pixels covers at most
        ``2*win_w/4 + 1`` beats (one more when it does not start on a lane-0
        boundary), which can arrive back to back; one more entry holds the
        marker that ends or aborts a capture at a frame boundary. The
        converter empties a line in ``2*win_w`` clocks, so when every line
        lasts at least that long (frame width >= ``8*win_w`` at 4 pixels a
        clock, even with no blanking at all) the FIFO is empty again before
        the next big-window line and never fills. Shorter lines make it fill
        and hold ``s_axis_video.tready`` low instead of dropping pixels.
        """
        return 2 * self._w // PPC + 2

    def elaborate(self, platform):
        m = Module()
        w, h = self._w, self._h

        m.submodules.tracker = tr = FrameTracker(self._max_w, self._max_h)
        xb_w, y_w = len(tr.xb), len(tr.y)
        m.submodules.select = sel = WindowSelect(w, h, xb_width=xb_w, y_width=y_w)
        m.submodules.box = box = BoxOverlay(xb_width=xb_w, y_width=y_w)
        m.submodules.grey = grey = GreyLanes(PPC, self._grey_bits)
        m.submodules.skid = skid = SkidBuffer(98)
        elay = entry_layout(w, h, PPC, self._grey_bits)
        fq = fifo.SyncFIFOBuffered(width=elay.size, depth=self.fifo_depth)
        ser = PixelSerializer(w, h, lanes=PPC, grey_bits=self._grey_bits)
        # the big stream's queue and converter hold nothing but capture state
        m.submodules.fifo = ResetInserter({"sync": self.soft_reset})(fq)
        m.submodules.ser = ResetInserter({"sync": self.soft_reset})(ser)

        en = Signal()          # stages A, B and C advance
        accept = Signal()
        s = self
        vi, vo = s.s_axis_video, s.m_axis_video
        m.d.comb += [
            # nothing is taken (and lost) while in (hard) reset; a soft
            # reset does not stop the video
            vi.tready.eq(en & ~ResetSignal()),
            accept.eq(vi.tvalid & vi.tready),
            tr.accept.eq(accept), tr.tuser.eq(vi.tuser), tr.tlast.eq(vi.tlast),
        ]
        latch = accept & vi.tuser

        # -- controls latched for the frame; stage A sees them one clock
        #    after the start of frame is accepted, together with that beat --
        wb_ = GREY_WEIGHT_BITS
        wr, wg, wb = Signal(wb_), Signal(wb_), Signal(wb_)
        with m.If(latch):
            m.d.sync += [wr.eq(s.grey_wr), wg.eq(s.grey_wg), wb.eq(s.grey_wb)]
        m.d.comb += [box.latch.eq(latch)] + [
            getattr(box, k).eq(getattr(s, k))
            for k in ("box_en", "box_x", "box_y", "box_w", "box_h", "box_thick", "box_colour")]

        # -- position and capture, latched per line until the decision: the
        #    tracker may deliver frame k's result up to frame k+1's window
        #    top row, long after that frame's start. The decision is taken
        #    on the accepted beat itself (not in stage A) so that it is
        #    known for the very next beat, even with 1-beat lines. --
        pos_x = Signal(X_WIDTH)
        pos_y = Signal(Y_WIDTH)
        decided = Signal()     # this frame's capture is decided: pos fixed
        relatch = Signal()
        top = Signal(Y_WIDTH)  # first in-frame row of the big window
        start = Signal()       # the capture begins on this line
        m.d.comb += [
            relatch.eq(accept & tr.in_frame & (tr.xb == 0) & (vi.tuser | ~decided)),
            top.eq(Mux(s.pos_y >= h, s.pos_y - h, 0)),
            start.eq(relatch & s.capture & (tr.y == top)),
        ]
        with m.If(relatch):
            m.d.sync += [pos_x.eq(s.pos_x), pos_y.eq(s.pos_y), decided.eq(tr.y >= top)]

        flags = data.StructLayout({
            "in_frame": 1, "sof": 1, "abort": 1, "close": 1, "h_known": 1, "last_line": 1,
            "frame_end": 1, "start": 1, "tuser": 1, "tlast": 1,
        })

        # -- stage A: the accepted beat and its position --
        a_valid = Signal()
        a_data = Signal(96)
        a_xb = Signal.like(tr.xb)
        a_y = Signal.like(tr.y)
        a_f = Signal(flags)
        with m.If(en):
            m.d.sync += [
                a_valid.eq(accept),
                a_data.eq(vi.tdata),
                a_xb.eq(tr.xb), a_y.eq(tr.y),
                a_f.in_frame.eq(tr.in_frame), a_f.sof.eq(tr.sof), a_f.abort.eq(tr.abort),
                a_f.close.eq(tr.close), a_f.h_known.eq(tr.h_known), a_f.last_line.eq(tr.last_line),
                a_f.frame_end.eq(tr.frame_end), a_f.start.eq(start),
                a_f.tuser.eq(vi.tuser), a_f.tlast.eq(vi.tlast),
            ]
            with m.If(~accept):
                m.d.sync += a_f.eq(0)

        # -- A -> B: lane selection, box, grey products --
        m.d.comb += [
            sel.pos_x.eq(pos_x), sel.pos_y.eq(pos_y), sel.xb.eq(a_xb), sel.y.eq(a_y),
            box.xb.eq(a_xb), box.y.eq(a_y), box.active.eq(a_f.in_frame), box.i_data.eq(a_data),
            grey.en.eq(en), grey.rgb.eq(a_data), grey.wr.eq(wr), grey.wg.eq(wg), grey.wb.eq(wb),
        ]
        b_valid = Signal()
        b_data = Signal(96)
        b_f = Signal(flags)
        b_big = Signal(PPC)
        b_win = Signal(PPC)
        b_col = Signal.like(sel.col)
        b_row = Signal.like(sel.row)
        b_row_last = Signal()
        b_redge = Signal()
        with m.If(en):
            m.d.sync += [
                b_valid.eq(a_valid), b_data.eq(box.o_data), b_f.eq(a_f),
                b_big.eq(sel.big), b_win.eq(sel.win), b_col.eq(sel.col), b_row.eq(sel.row),
                b_row_last.eq(sel.row_last), b_redge.eq(sel.right_edge),
            ]

        # -- B -> C: capture bookkeeping --
        live = Signal()        # this frame's capture is running
        started = Signal()     # its first pixel is out
        pend = Signal()        # the last entry written is a `maybe`
        kill = b_f.abort & live
        endp = b_f.close & pend
        live_new = Signal()
        started_new = Signal()
        m.d.comb += [
            live_new.eq(b_f.start | (~b_f.sof & live & ~b_f.abort)),
            started_new.eq(~b_f.sof & started),
        ]
        lanes = Signal(PPC)
        m.d.comb += lanes.eq(b_big & Cat(*([b_f.in_frame & live_new] * PPC)))
        any_sel = lanes.any()
        eol = b_f.tlast | b_redge
        bottom = b_row_last | b_f.last_line
        final = any_sel & eol & bottom
        maybe = any_sel & eol & ~bottom & ~b_f.h_known
        push = any_sel | kill | endp
        with m.If(en & b_valid):
            m.d.sync += [
                live.eq(live_new & ~final & ~b_f.frame_end),
                started.eq(started_new | any_sel),
            ]
            with m.If(push):
                m.d.sync += pend.eq(maybe)

        c_valid = Signal()
        c_data = Signal(98)
        c_push = Signal()
        c_e = Signal(elay)
        with m.If(en):
            m.d.sync += [
                c_valid.eq(b_valid),
                c_data.eq(Cat(b_data, b_f.tuser, b_f.tlast)),
                c_push.eq(b_valid & push),
                c_e.mask.eq(lanes), c_e.win.eq(b_win & lanes), c_e.col.eq(b_col), c_e.row.eq(b_row),
                c_e.first.eq(any_sel & ~started_new), c_e.final.eq(final), c_e.maybe.eq(maybe),
                c_e.end_prev.eq(endp), c_e.abort_prev.eq(kill),
            ]
        w_e = Signal(elay)
        m.d.comb += [w_e.eq(c_e), w_e.grey.eq(grey.grey)]

        # -- soft reset: forget the capture, keep every beat. The beats in
        #    stages A to C stay as they are but lose their capture flags
        #    (placed after the stage logic: these assignments win). --
        with m.If(s.soft_reset):
            m.d.sync += [pos_x.eq(0), pos_y.eq(0), decided.eq(0),
                         live.eq(0), started.eq(0), pend.eq(0),
                         a_f.start.eq(0), b_f.start.eq(0), c_push.eq(0)]

        # -- C: to the skid buffer and the FIFO, together or not at all --
        m.d.comb += [
            en.eq(~c_valid | (skid.i.ready & (~c_push | fq.w_rdy))),
            skid.i.valid.eq(c_valid & (~c_push | fq.w_rdy)),
            skid.i.payload.eq(c_data),
            fq.w_en.eq(c_valid & c_push & skid.i.ready),
            fq.w_data.eq(w_e),
            vo.tvalid.eq(skid.o.valid),
            skid.o.ready.eq(vo.tready),
            vo.tdata.eq(skid.o.payload[:96]),
            vo.tuser.eq(skid.o.payload[96]),
            vo.tlast.eq(skid.o.payload[97]),
        ]

        # -- FIFO -> converter -> big --
        m.d.comb += [
            ser.i.valid.eq(fq.r_rdy),
            ser.i.payload.eq(fq.r_data),
            fq.r_en.eq(ser.i.ready),
        ]
        wiring.connect(m, ser.o, wiring.flipped(s.big))

        # -- status --
        m.d.sync += [
            s.sof.eq(tr.sof),
            s.eof.eq(tr.complete_prev | tr.frame_end),
            s.frame_count.eq(s.frame_count + tr.complete_prev + tr.frame_end),
        ]
        m.d.comb += [
            s.big_done.eq(ser.done), s.big_abort.eq(ser.abort),
            s.in_sync.eq(tr.in_sync), s.frame_w.eq(tr.frame_w), s.frame_h.eq(tr.frame_h),
        ]
        for name in ERROR_PORTS:
            cnt, ev = getattr(s, name), getattr(tr, name)
            with m.If(s.clear_errors):
                m.d.sync += cnt.eq(ev)
            with m.Elif(ev & (cnt != (1 << ERROR_COUNTER_WIDTH) - 1)):
                m.d.sync += cnt.eq(cnt + 1)
        return m
