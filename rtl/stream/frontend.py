# SPDX-License-Identifier: BSD-2-Clause
"""Video front end of the PL: pass-through with box overlay, framing checks and
the big-window capture (paper section IV-B), at a sampling step of ``2**k``.

Data path (``docs/stream.md`` has the full description)::

    s_axis_video --+-- A: input register, FrameTracker (framing, errors)
                   |   B: WindowSelect (cells of 2^k) + BoxOverlay + grey products
                   |   C: grey sum, lane_sums (cell sums of a line), capture bookkeeping
                   +-> SkidBuffer ---------------------------> m_axis_video
                   +-> FIFO of entries -> PixelSerializer (4 -> 1)
                                      -> CellAccumulator (cell rows, means) -> big

Stages A to C advance together on one enable; the pipeline stops only when
the skid buffer is full (``m_axis_video.tready`` low) or when an entry must
go into a full FIFO (the ``big`` consumer is slow or lines are short). A stop
shows as ``s_axis_video.tready`` low; nothing is ever dropped.

The grey weights and the box controls are latched at every accepted
``tuser`` beat and apply to that whole frame: the box drawn on frame ``k``
shows whatever position the tracker had written before frame ``k`` began,
i.e. its result for frame ``k - 1`` (one frame of latency).

``pos_x``, ``pos_y``, ``pos_k`` and ``capture`` are taken as late as
possible instead: re-latched at the first beat of every line until the
frame's capture is decided at the big window's first in-frame row (captured
from there, or not at all). The tracker core then only has to finish frame
``k`` before frame ``k + 1``'s window begins, not before its start of frame
(``docs/stream.md``, "Controls and their latching").

``soft_reset`` (``COMMAND.soft_reset`` of the register file) resets the
capture only: the position and capture latches, the capture bookkeeping,
the capture flags of the beats in flight, the FIFO, the converter and the
cell accumulator. The video registers (stages A to C, the skid buffer), the
box overlay, the framing state and the counters carry on, so the video is
never touched.
"""

from types import SimpleNamespace

from amaranth import Cat, Module, Mux, ResetSignal, Signal
from amaranth.hdl import ResetInserter
from amaranth.lib import data, fifo, stream, wiring
from amaranth.lib.wiring import In, Out

from ..interfaces import VideoStreamSignature
from ..spec.params import (BOX_SIZE_WIDTH, BUILD_MAX_HEIGHT, BUILD_MAX_WIDTH, GREY_WEIGHT_BITS,
                           X_WIDTH, Y_WIDTH, FixedParams, check_frame_limits, check_window,
                           grey_format)
from ..spec.regmap import DECIM_WIDTH, ERROR_COUNTER_WIDTH, FRAMING_ERRORS
from .box import BoxOverlay
from .decim import CellAccumulator, lane_sums
from .framing import FrameTracker
from .grey import GreyLanes
from .select import WindowSelect
from .skid import SkidBuffer
from .widthconv import PixelSerializer, big_layout, check_decim_max, entry_layout, k_shape

__all__ = ["VideoFrontEnd", "big_layout", "ERROR_PORTS", "WIN_SEEN_DELAY"]

#: Clocks from a beat's transfer on ``s_axis_video`` to its ``win_seen``
#: (stages A and B: the flag is raised as the beat leaves stage B).
WIN_SEEN_DELAY = 2

PPC = 4
#: Names of the error counter outputs: ``err_<name>`` for every framing
#: error of the register map.
ERROR_PORTS = tuple(f"err_{name}" for name in FRAMING_ERRORS)
#: Controls latched at the start of frame for the box overlay.
_BOX_CONTROLS = ("box_en", "box_x", "box_y", "box_w", "box_h", "box_thick", "box_colour")

def _signals(prefix, **shapes):
    """Signals of the given shapes named ``prefix + name`` (the names in the
    emitted Verilog), in a namespace."""
    return SimpleNamespace(**{n: Signal(shape, name=prefix + n) for n, shape in shapes.items()})


_FLAGS = data.StructLayout({
    "in_frame": 1, "sof": 1, "abort": 1, "close": 1, "h_known": 1, "last_line": 1,
    "frame_end": 1, "start": 1, "tuser": 1, "tlast": 1,
})


class VideoFrontEnd(wiring.Component):
    """Pass the 4-pixel-per-clock video through, draw the box, capture the big
    window as grey pixels, or as the means of cells of ``2**k x 2**k`` pixels.

    Parameters
    ----------
    max_width : int
        Longest accepted line, a multiple of 4 from 8 to
        :data:`rtl.spec.params.MAX_FRAME_WIDTH`.
    max_height : int
        Most lines in a frame, 1 to :data:`rtl.spec.params.MAX_FRAME_HEIGHT`.
    win_w, win_h : int
        Tracking window in cells, powers of two from 8 to 1024; the big
        window is ``2*win_w x 2*win_h`` cells.
    grey_bits : int
        Width of the captured grey, 8 or 10 (``FixedParams.grey_bits``).
    decim_max : int
        Largest log2 step, 0 to 6 (``FixedParams.decim_max``): ``pos_k``
        above it is taken as ``decim_max``. Sets the width of the cell sums.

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
    pos_x : In(X_WIDTH), pos_y : In(Y_WIDTH), pos_k : In(DECIM_WIDTH), capture : In(1)
        Big-window centre, log2 step and capture request, latched at the
        first beat of every line of a frame until the frame's capture
        decision (at the first line at or below ``max(Y - H*2**k, 0)``,
        ``Y = (pos_y >> k) << k``), then held until the next start of frame.
    clear_errors : In(1)
    soft_reset : In(1)
        Reset the capture state this clock (the big stream restarts clean,
        the consumer is reset with it); the video is not affected.
    big : Out(stream.Signature(big_layout(win_w, win_h, grey_bits)))
        In-frame cells of the big window, one a clock, raster order, each
        the rounded mean of its pixels.
    frame_w : Out(X_WIDTH), frame_h : Out(Y_WIDTH), frame_count : Out(32)
    sof, eof, big_done, big_abort, in_sync : Out(1)
    win_seen : Out(1)
        A pixel of the captured frame's tracking window (the ``W x H`` cells
        at the frame's position and step) leaves stage B,
        :data:`WIN_SEEN_DELAY` clocks after its transfer: the last one of a
        frame starts the core's position latency count.
    err_early_tlast, err_late_tlast, err_missing_sof, err_mid_sof : Out(16)
        :data:`ERROR_PORTS`, ``ERROR_COUNTER_WIDTH`` bits; saturating,
        cleared by ``clear_errors``.
    """

    def __init__(self, max_width=BUILD_MAX_WIDTH, max_height=BUILD_MAX_HEIGHT, win_w=64, win_h=64,
                 grey_bits=FixedParams.grey_bits, decim_max=FixedParams.decim_max):
        check_frame_limits(max_width, max_height, PPC)
        for name, v in (("win_w", win_w), ("win_h", win_h)):
            if not isinstance(v, int) or isinstance(v, bool):
                raise TypeError(f"{name}={v!r} must be an int")
            check_window(name, v)
        self._max_w, self._max_h = max_width, max_height
        self._w, self._h = win_w, win_h
        self._grey_bits = grey_format(grey_bits).bits
        self._decim_max = check_decim_max(decim_max)
        wb = GREY_WEIGHT_BITS
        super().__init__({
            "s_axis_video": In(VideoStreamSignature(24 * PPC)),
            "m_axis_video": Out(VideoStreamSignature(24 * PPC)),
            "grey_wr": In(wb), "grey_wg": In(wb), "grey_wb": In(wb),
            "pos_x": In(X_WIDTH), "pos_y": In(Y_WIDTH), "pos_k": In(DECIM_WIDTH),
            "capture": In(1),
            "box_en": In(1), "box_x": In(X_WIDTH), "box_y": In(Y_WIDTH),
            "box_w": In(BOX_SIZE_WIDTH), "box_h": In(BOX_SIZE_WIDTH),
            "box_thick": In(2), "box_colour": In(24),
            "clear_errors": In(1), "soft_reset": In(1),
            "big": Out(stream.Signature(big_layout(win_w, win_h, grey_bits))),
            "frame_w": Out(X_WIDTH), "frame_h": Out(Y_WIDTH), "frame_count": Out(32),
            "sof": Out(1), "eof": Out(1), "big_done": Out(1), "big_abort": Out(1),
            "in_sync": Out(1), "win_seen": Out(1),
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
    def decim_max(self):
        return self._decim_max

    @property
    def latency(self):
        """Clocks from a beat's transfer on ``s_axis_video`` to its transfer on
        ``m_axis_video`` when nothing stalls: stages A, B, C and the skid
        buffer's output register."""
        return 3 + SkidBuffer.LATENCY

    @property
    def big_latency(self):
        """Clocks from the transfer of a beat on ``s_axis_video`` to its first
        big-window pixel on ``big`` at ``k = 0`` when the FIFO, converter and
        accumulator are idle: stages A to C, the FIFO (write, memory read,
        output register), the converter and the cell accumulator."""
        return 3 + 2 + PixelSerializer.LATENCY + CellAccumulator.LATENCY

    @property
    def fifo_depth(self):
        """Entries of the beat FIFO.

        The converter sees at most ``2*win_w`` lanes per big-window line at
        every step ``k`` (one per cell), and takes one a clock without a
        bubble; the cell accumulator after it takes one a clock too.

        * ``k = 0``: a line covers at most ``2*win_w/4 + 1`` entries of up to
          4 lanes (one more when it does not start on a lane-0 boundary),
          which can arrive back to back: the FIFO holds them all.
        * ``k = 1``: at most ``win_w + 1`` entries of 2 lanes back to back;
          one leaves every two clocks, so about half of them wait, fewer
          than at ``k = 0``.
        * ``k >= 2``: one lane an entry, at most one entry a clock: a few wait.

        One more entry holds the marker that ends or aborts a capture at a
        frame boundary. The converter empties a line in ``2*win_w`` clocks,
        so when every line lasts at least that long (frame width
        ``>= 8*win_w`` at 4 pixels a clock, even with no blanking at all) the
        FIFO is empty again before the next big-window line and never fills.
        Shorter lines make it fill and hold ``s_axis_video.tready`` low
        instead of dropping pixels.
        """
        return 2 * self._w // PPC + 2

    def elaborate(self, platform):
        m = Module()
        s = self
        p = self._parts(m)
        tr = p.tracker
        vi = s.s_axis_video
        en = Signal()          # stages A, B and C advance
        accept = Signal()
        m.d.comb += [
            # nothing is taken (and lost) while in (hard) reset; a soft
            # reset does not stop the video
            vi.tready.eq(en & ~ResetSignal()),
            accept.eq(vi.tvalid & vi.tready),
            tr.accept.eq(accept), tr.tuser.eq(vi.tuser), tr.tlast.eq(vi.tlast),
        ]
        pos = self._position(m, tr, accept)
        a = self._stage_a(m, p, en, accept, pos)
        b = self._stage_b(m, p, en, a, pos)
        c = self._stage_c(m, p, en, b)

        # -- soft reset: forget the capture, keep every beat. The beats in
        #    stages A to C stay as they are but lose their capture flags
        #    (placed after the stage logic: these assignments win). --
        with m.If(s.soft_reset):
            m.d.sync += [pos.x.eq(0), pos.y.eq(0), pos.k.eq(0), pos.decided.eq(0),
                         c.live.eq(0), c.started.eq(0), c.pend.eq(0),
                         a.f.start.eq(0), b.f.start.eq(0), c.push.eq(0)]
        self._outputs(m, p, en, c)
        return m

    def _parts(self, m):
        """The submodules; the capture path's reset by ``soft_reset`` too."""
        w, h, gb, dmax = self._w, self._h, self._grey_bits, self._decim_max
        p = SimpleNamespace()
        m.submodules.tracker = p.tracker = FrameTracker(self._max_w, self._max_h)
        xb_w, y_w = len(p.tracker.xb), len(p.tracker.y)
        m.submodules.select = p.sel = WindowSelect(w, h, xb_width=xb_w, y_width=y_w,
                                                   decim_max=dmax)
        m.submodules.box = p.box = BoxOverlay(xb_width=xb_w, y_width=y_w)
        m.submodules.grey = p.grey = GreyLanes(PPC, gb)
        m.submodules.skid = p.skid = SkidBuffer(98)
        p.elay = entry_layout(w, h, PPC, gb, dmax)
        p.fq = fifo.SyncFIFOBuffered(width=p.elay.size, depth=self.fifo_depth)
        p.ser = PixelSerializer(w, h, lanes=PPC, grey_bits=gb, decim_max=dmax)
        p.acc = CellAccumulator(w, h, grey_bits=gb, decim_max=dmax)
        # the big stream's queue, converter and accumulator hold nothing but capture state
        soft = {"sync": self.soft_reset}
        m.submodules.fifo = ResetInserter(soft)(p.fq)
        m.submodules.ser = ResetInserter(soft)(p.ser)
        m.submodules.acc = ResetInserter(soft)(p.acc)
        return p

    def _position(self, m, tr, accept):
        """Position, step and capture, latched per line until the decision:
        the tracker may deliver frame k's result up to frame k+1's window
        top row, long after that frame's start. The decision is taken on
        the accepted beat itself (not in stage A) so that it is known for
        the very next beat, even with 1-beat lines."""
        s, h, dmax = self, self._h, self._decim_max
        pos = _signals("pos_", x=X_WIDTH, y=Y_WIDTH, k=k_shape(dmax), decided=1, start=1)
        k_in = Signal.like(pos.k)   # a step above decim_max is decim_max
        cv = Signal(Y_WIDTH)        # the centre's cell row
        top = Signal(Y_WIDTH)       # first in-frame row of the big window: a cell row's first
        relatch = Signal()
        m.d.comb += [
            k_in.eq(Mux(s.pos_k > dmax, dmax, s.pos_k)),
            cv.eq(s.pos_y >> k_in),
            relatch.eq(accept & tr.in_frame & (tr.xb == 0) & (s.s_axis_video.tuser | ~pos.decided)),
            top.eq(Mux(cv >= h, (cv - h) << k_in, 0)),
            pos.start.eq(relatch & s.capture & (tr.y == top)),
        ]
        with m.If(relatch):
            m.d.sync += [pos.x.eq(s.pos_x), pos.y.eq(s.pos_y), pos.k.eq(k_in),
                         pos.decided.eq(tr.y >= top)]
        return pos

    def _stage_a(self, m, p, en, accept, pos):
        """Stage A: the accepted beat, its position and flags; the frame's
        grey weights and box controls (seen by stage A one clock after the
        start of frame is accepted, together with that beat)."""
        s, tr, vi = self, p.tracker, self.s_axis_video
        latch = accept & vi.tuser
        wb_ = GREY_WEIGHT_BITS
        a = _signals("a_", valid=1, data=96, xb=tr.xb.shape(), y=tr.y.shape(), f=_FLAGS,
                     wr=wb_, wg=wb_, wb=wb_)
        with m.If(latch):
            m.d.sync += [a.wr.eq(s.grey_wr), a.wg.eq(s.grey_wg), a.wb.eq(s.grey_wb)]
        m.d.comb += [p.box.latch.eq(latch)] + [getattr(p.box, n).eq(getattr(s, n))
                                               for n in _BOX_CONTROLS]
        f = a.f
        with m.If(en):
            m.d.sync += [
                a.valid.eq(accept), a.data.eq(vi.tdata), a.xb.eq(tr.xb), a.y.eq(tr.y),
                f.in_frame.eq(tr.in_frame), f.sof.eq(tr.sof), f.abort.eq(tr.abort),
                f.close.eq(tr.close), f.h_known.eq(tr.h_known), f.last_line.eq(tr.last_line),
                f.frame_end.eq(tr.frame_end), f.start.eq(pos.start),
                f.tuser.eq(vi.tuser), f.tlast.eq(vi.tlast),
            ]
            with m.If(~accept):
                m.d.sync += f.eq(0)
        return a

    def _stage_b(self, m, p, en, a, pos):
        """A -> B: lane (cell) selection, box, grey products."""
        sel, box, grey = p.sel, p.box, p.grey
        m.d.comb += [
            sel.pos_x.eq(pos.x), sel.pos_y.eq(pos.y), sel.pos_k.eq(pos.k),
            sel.xb.eq(a.xb), sel.y.eq(a.y),
            box.xb.eq(a.xb), box.y.eq(a.y), box.active.eq(a.f.in_frame), box.i_data.eq(a.data),
            grey.en.eq(en), grey.rgb.eq(a.data), grey.wr.eq(a.wr), grey.wg.eq(a.wg),
            grey.wb.eq(a.wb),
        ]
        names = ("row_last", "right_edge", "cell_start", "cell_end", "sub_first", "sub_last")
        b = _signals("b_", valid=1, data=96, f=_FLAGS, big=PPC, win=PPC, col=sel.col.shape(),
                     row=sel.row.shape(), k=pos.k.shape(), **dict.fromkeys(names, 1))
        with m.If(en):
            m.d.sync += [
                b.valid.eq(a.valid), b.data.eq(box.o_data), b.f.eq(a.f),
                b.big.eq(sel.big), b.win.eq(sel.win), b.col.eq(sel.col), b.row.eq(sel.row),
                b.k.eq(pos.k),
            ] + [getattr(b, n).eq(getattr(sel, n)) for n in names]
        return b

    def _stage_c(self, m, p, en, b):
        """B -> C: capture bookkeeping, per cell. A beat *takes* its cells
        (pushes them) when it ends a cell or its line; at ``k >= 3`` the
        other beats of a cell only add to :func:`rtl.stream.decim.lane_sums`'
        running sum."""
        # live: this frame's capture is running; started: its first cell is
        # pushed; pend: the last entry written is a `maybe`
        c = _signals("c_", live=1, started=1, pend=1, valid=1, data=98, push=1, e=p.elay,
                     lanes=PPC, win=PPC, cell_start=1)
        f = b.f
        kill = f.abort & c.live
        endp = f.close & c.pend
        live_new = Signal()
        started_new = Signal()
        m.d.comb += [
            live_new.eq(f.start | (~f.sof & c.live & ~f.abort)),
            started_new.eq(~f.sof & c.started),
        ]
        lanes = Signal(PPC)
        m.d.comb += lanes.eq(b.big & Cat(*([f.in_frame & live_new] * PPC)))
        take = lanes.any() & (b.cell_end | f.tlast)
        # the core's position latency counts from the last of these
        m.d.comb += self.win_seen.eq(en & b.valid & take & (b.win & lanes).any())
        eol = f.tlast | b.right_edge
        bottom = b.row_last | f.last_line
        final = take & eol & bottom
        maybe = take & eol & ~bottom & ~f.h_known
        push = take | kill | endp
        with m.If(en & b.valid):
            m.d.sync += [
                c.live.eq(live_new & ~final & ~f.frame_end),
                c.started.eq(started_new | take),
            ]
            with m.If(push):
                m.d.sync += c.pend.eq(maybe)
        e = c.e
        with m.If(en):
            m.d.sync += [
                c.valid.eq(b.valid),
                c.data.eq(Cat(b.data, f.tuser, f.tlast)),
                c.push.eq(b.valid & push),
                c.lanes.eq(Mux(take, lanes, 0)), c.win.eq(Mux(take, b.win & lanes, 0)),
                c.cell_start.eq(b.cell_start),
                e.col.eq(b.col), e.row.eq(b.row),
                e.first.eq(take & ~started_new), e.final.eq(final), e.maybe.eq(maybe),
                e.end_prev.eq(endp), e.abort_prev.eq(kill),
                e.line.k.eq(b.k), e.line.sub_first.eq(b.sub_first),
                e.line.emit.eq(b.sub_last | bottom),
            ]
        return c

    def _outputs(self, m, p, en, c):
        """Stage C to the skid buffer and the FIFO (together or not at all),
        the big-window path, the status and the counters."""
        s, tr, skid, fq, ser, acc = self, p.tracker, p.skid, p.fq, p.ser, p.acc
        vo = s.m_axis_video
        # the cells of the beat (sums of its lanes, running sum of a cell)
        sums, mask, win = lane_sums(m, c.e.line.k, p.grey.grey, c.lanes, c.win, c.cell_start,
                                    en & c.valid, lanes=PPC, grey_bits=self._grey_bits,
                                    decim_max=self._decim_max)
        w_e = Signal(p.elay)
        m.d.comb += [w_e.eq(c.e), w_e.grey.eq(Cat(*sums)), w_e.mask.eq(Cat(*mask)),
                     w_e.win.eq(Cat(*win))]
        m.d.comb += [
            en.eq(~c.valid | (skid.i.ready & (~c.push | fq.w_rdy))),
            skid.i.valid.eq(c.valid & (~c.push | fq.w_rdy)),
            skid.i.payload.eq(c.data),
            fq.w_en.eq(c.valid & c.push & skid.i.ready),
            fq.w_data.eq(w_e),
            vo.tvalid.eq(skid.o.valid),
            skid.o.ready.eq(vo.tready),
            vo.tdata.eq(skid.o.payload[:96]),
            vo.tuser.eq(skid.o.payload[96]),
            vo.tlast.eq(skid.o.payload[97]),
            # FIFO -> converter -> accumulator -> big
            ser.i.valid.eq(fq.r_rdy),
            ser.i.payload.eq(fq.r_data),
            fq.r_en.eq(ser.i.ready),
            acc.abort_in.eq(ser.abort),
        ]
        wiring.connect(m, ser.o, acc.i)
        wiring.connect(m, acc.o, wiring.flipped(s.big))

        m.d.sync += [
            s.sof.eq(tr.sof),
            s.eof.eq(tr.complete_prev | tr.frame_end),
            s.frame_count.eq(s.frame_count + tr.complete_prev + tr.frame_end),
        ]
        m.d.comb += [
            s.big_done.eq(acc.done), s.big_abort.eq(acc.abort),
            s.in_sync.eq(tr.in_sync), s.frame_w.eq(tr.size_w), s.frame_h.eq(tr.size_h),
        ]
        for name in ERROR_PORTS:
            cnt, ev = getattr(s, name), getattr(tr, name)
            with m.If(s.clear_errors):
                m.d.sync += cnt.eq(ev)
            with m.Elif(ev & (cnt != (1 << ERROR_COUNTER_WIDTH) - 1)):
                m.d.sync += cnt.eq(cnt + 1)
