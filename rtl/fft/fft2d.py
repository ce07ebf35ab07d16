# SPDX-License-Identifier: BSD-2-Clause
"""2-D FFT/IFFT of a ``W x H`` block: rows, a working memory, columns.

Natural raster order in, natural raster order out; the arithmetic is
:func:`rtl.fft.model.fft2d` bit for bit.

Passes over the working memory (``W*H`` complex words, one simple dual-port
block RAM, read port non-transparent, so nothing relies on Vivado's handling
of transparent ports):

1. ROWS: input samples stream straight into the ``W``-point core; each
   output ``p`` of row ``r`` is written at ``(r, bitrev(p))``.
2. COLS: column ``c`` is read top to bottom into the ``H``-point core; its
   output ``p`` is written at ``(bitrev(p), c)``.
3. OUT: the memory is read in raster order onto the output stream.

The ROWS pass of the next block overlaps the OUT pass of the current one:
input sample ``k`` of the next block is accepted only after sample ``k`` of
the current block has been read, so no write can overtake a read. For a
square block one core serves both passes (the passes never overlap inside
it); for ``W != H`` there are two cores.

The direction (``inverse``) is taken from the first sample of a block and
applies to the whole block. ``first``/``last`` are checked on the input
(sticky ``framing_error``) and regenerated on the output.

An auxiliary read port (``aux_addr``/``aux_en``/``aux_data``, data one clock
after the address) reads the memory while ``busy`` is low, e.g. to revisit
the response around its peak.

Column order (``cols_out``, taken with a block's first sample like
``inverse``): the block's results leave as the COLS pass writes them, column
by column, each column in the core's bit-reversed order (output ``k`` is the
result at row ``bitrev(k mod H)``, column ``k div H``), and there is no OUT
pass: ``W*H`` clocks earlier, and the memory holds the whole result for the
auxiliary port when ``busy`` falls. The column core cannot wait, so the
consumer must be ready on every such sample; one that is not sets
``framing_error``.
"""

from amaranth import Cat, Module, Mux, Signal
from amaranth.lib import fifo, stream, wiring
from amaranth.lib.memory import Memory
from amaranth.lib.wiring import In, Out

from ..spec.memories import ram_attrs
from ..spec.params import ilog2, is_pow2
from .model import fft2d as fft2d_model
from .r22sdf import R22SDF, fft_layout

__all__ = ["FFT2D"]


def _bitrev_expr(v, bits):
    return Cat(*[v[bits - 1 - k] for k in range(bits)]) if bits else v


class _Params:
    """The subset of FixedParams the 2-D model needs."""

    def __init__(self, w, h, width, tw, rows, cols, rounding):
        self.win_w, self.win_h = w, h
        self.fft_width, self.twiddle_width = width, tw
        self.row_scaling, self.col_scaling = rows, cols
        self.fft_rounding = rounding


class FFT2D(wiring.Component):
    """Row-column 2-D transform with one (square) or two 1-D cores.

    Parameters
    ----------
    w, h : int
        Block width and height, powers of two from 8 to 1024.
    width, twiddle_width, rounding
        As :class:`~rtl.fft.r22sdf.R22SDF`.
    row_scaling, col_scaling : tuple or None
        Per-stage shifts of the row and column transforms.
    """

    def __init__(self, w=64, h=64, *, width=32, twiddle_width=18, row_scaling=None,
                 col_scaling=None, rounding="convergent"):
        for name, v in (("w", w), ("h", h)):
            if not is_pow2(v) or not 8 <= v <= 1024:
                raise ValueError(f"{name}={v!r} must be a power of two from 8 to 1024")
        self._w, self._h = w, h
        self._width = width
        self.core_r = R22SDF(w, width=width, twiddle_width=twiddle_width, scaling=row_scaling,
                             rounding=rounding)
        self.core_c = self.core_r if h == w else R22SDF(
            h, width=width, twiddle_width=twiddle_width, scaling=col_scaling, rounding=rounding)
        self._mp = _Params(w, h, width, twiddle_width,
                           tuple(row_scaling or (1,) * ilog2(w)),
                           tuple(col_scaling or (1,) * ilog2(h)), rounding)
        n = w * h
        super().__init__({
            "i": In(stream.Signature(fft_layout(width))),
            "o": Out(stream.Signature(fft_layout(width))),
            "busy": Out(1),
            "aux_addr": In(range(n)),
            "aux_en": In(1),
            "aux_data": Out(2 * width),
            "overflow": Out(1),
            "framing_error": Out(1),
            "clear": In(1),
            "cols_out": In(1),
        })

    @property
    def width(self):
        return self._width

    @property
    def shape(self):
        return (self._h, self._w)

    def _flush_slots(self, core):
        """Slots a core stays busy after the last sample of a pass: whole
        phantom transforms until its last real output has left."""
        return ((core.latency - 1) // core.n + 1) * core.n

    @property
    def _col_start(self):
        """Clocks from the first input sample to the first column sample."""
        n = self._w * self._h
        start = n + self.core_r.latency + 3
        if self.core_c is self.core_r:
            start = max(start, n + self._flush_slots(self.core_r))
        return start

    @property
    def latency(self):
        """Clocks from the first input sample of an isolated block to its first
        output sample, with no gaps and no back-pressure: the ROWS pass, the
        COLS pass, each with its core's latency, plus 5 clocks of memory and
        state-machine turnaround; with one shared core the COLS pass also waits
        for the ROWS flush (see :meth:`_flush_slots`)."""
        n = self._w * self._h
        return self._col_start + n + self.core_c.latency + 2

    @property
    def block_period(self):
        """Clocks between the first samples of back-to-back blocks: the next
        ROWS pass overlaps the OUT pass."""
        n = self._w * self._h
        t = self.latency - 1
        if self.core_c is self.core_r:
            t = max(t, self._col_start + n + self._flush_slots(self.core_c))
        return t

    def model(self, re, im, inverse=False):
        return fft2d_model(re, im, self._mp, inverse=inverse)

    def elaborate(self, platform):
        m = Module()
        W, H, w = self._w, self._h, self._width
        n = W * H
        lw, lh = ilog2(W), ilog2(H)
        m.submodules.core_r = cr = self.core_r
        if self.core_c is not cr:
            m.submodules.core_c = cc = self.core_c
        else:
            cc = cr
        shared = cc is cr

        mem = Memory(shape=2 * w, depth=n, init=[], attrs=ram_attrs("fft_work"))
        m.submodules.mem = mem
        wp = mem.write_port()
        rp = mem.read_port()   # non-transparent

        # -- input side: ROWS pass ------------------------------------------
        in_idx = Signal(range(n))          # next input sample of the current input block
        in_active = Signal()               # an input block has started
        in_inverse = Signal()
        in_cols = Signal()                 # the input block's cols_out
        out_idx = Signal(range(n + 1))     # samples read by the OUT pass so far
        # where the main state machine (below) is
        idle = Signal()
        col_feed = Signal()      # COLS: the column core reads from the memory
        out_reading = Signal()   # OUT: the output stream reads from the memory
        rows_written = Signal(range(n + 1))
        rows_done = Signal()

        # A block may start in IDLE, or during OUT when no complete block is
        # already waiting for its COLS pass; a started block continues. During
        # OUT, input sample k waits until sample k of the current block has
        # been read.
        pending = Signal()
        may_take = Signal()
        interlock_ok = (~out_reading) | (in_idx < out_idx) | (out_idx == n)
        start_ok = idle | (out_reading & ~pending)
        m.d.comb += may_take.eq((in_active | start_ok) & interlock_ok)
        core_in_from_input = Signal()
        m.d.comb += core_in_from_input.eq(~shared | ~col_feed)
        take = Signal()
        col_i = Signal(range(W))
        m.d.comb += [
            take.eq(self.i.valid & self.i.ready),
        ]
        with m.If(core_in_from_input):
            m.d.comb += [
                # between the rows of a block the next row pushes the last
                # one out: no phantom transform (a slow input, e.g. F*Hc)
                cr.hold.eq(in_active),
                cr.i.valid.eq(self.i.valid & may_take),
                self.i.ready.eq(cr.i.ready & may_take),
                cr.i.payload.re.eq(self.i.payload.re),
                cr.i.payload.im.eq(self.i.payload.im),
                cr.i.payload.inverse.eq(Mux(in_idx == 0, self.i.payload.inverse, in_inverse)),
                cr.i.payload.first.eq(col_i == 0),
                cr.i.payload.last.eq(col_i == W - 1),
            ]
        bad_frame = Signal()
        with m.If(take):
            m.d.sync += [
                in_idx.eq(Mux(in_idx == n - 1, 0, in_idx + 1)),
                col_i.eq(Mux(col_i == W - 1, 0, col_i + 1)),
            ]
            with m.If(in_idx == 0):
                m.d.sync += [in_inverse.eq(self.i.payload.inverse), in_cols.eq(self.cols_out),
                             in_active.eq(1)]
            with m.If(in_idx == n - 1):
                m.d.sync += [in_active.eq(0), pending.eq(1)]
            m.d.comb += bad_frame.eq((self.i.payload.first != (in_idx == 0)) |
                                     (self.i.payload.last != (in_idx == n - 1)))

        # -- core outputs: write back at bit-reversed addresses ---------------
        # Row outputs come from cr; column outputs from cc. With a shared core
        # the passes alternate in whole blocks, so a pass flag tracks them.
        ro_cnt = Signal(range(n))
        co_cnt = Signal(range(n))
        out_is_col = Signal()   # shared core: the outputs now leaving belong to COLS
        w_row = Signal()
        w_col = Signal()
        if shared:
            m.d.comb += [cr.o.ready.eq(1), w_row.eq(cr.o.valid & ~out_is_col),
                         w_col.eq(cr.o.valid & out_is_col)]
            row_data = col_data = cr.o.payload
        else:
            m.d.comb += [cr.o.ready.eq(1), cc.o.ready.eq(1), w_row.eq(cr.o.valid),
                         w_col.eq(cc.o.valid)]
            row_data, col_data = cr.o.payload, cc.o.payload
        r_row = ro_cnt[lw:] if lh else 0
        r_pos = ro_cnt[:lw]
        c_col = co_cnt[lh:]
        c_pos = co_cnt[:lh]
        with m.If(w_row):
            m.d.comb += [
                wp.en.eq(1),
                wp.addr.eq(Cat(_bitrev_expr(r_pos, lw), r_row)),
                wp.data.eq(Cat(row_data.re, row_data.im)),
            ]
            m.d.sync += ro_cnt.eq(Mux(ro_cnt == n - 1, 0, ro_cnt + 1))
            with m.If(ro_cnt == n - 1):
                if shared:
                    m.d.sync += out_is_col.eq(1)
        with m.Elif(w_col):
            m.d.comb += [
                wp.en.eq(1),
                wp.addr.eq(Cat(c_col, _bitrev_expr(c_pos, lh))),
                wp.data.eq(Cat(col_data.re, col_data.im)),
            ]
            m.d.sync += co_cnt.eq(Mux(co_cnt == n - 1, 0, co_cnt + 1))
            with m.If(co_cnt == n - 1):
                if shared:
                    m.d.sync += out_is_col.eq(0)

        # -- memory reads: COLS feed, OUT pass, auxiliary port -----------------
        # Reads are one clock late; a small FIFO takes the returning data so
        # back-pressure never loses a read.
        rd_fifo = fifo.SyncFIFO(width=2 * w + 2, depth=4)
        m.submodules.rd_fifo = rd_fifo
        inflight = Signal()
        inflight_tag = Signal(2)     # first/last of the sample being read
        rd_issue = Signal()
        rd_addr = Signal(range(n))
        rd_tag = Signal(2)
        space = (rd_fifo.level + inflight) < rd_fifo.depth - 1
        m.d.comb += [
            rp.en.eq(rd_issue | (self.aux_en & ~self.busy)),
            rp.addr.eq(Mux(rd_issue, rd_addr, self.aux_addr)),
            self.aux_data.eq(rp.data),
            rd_fifo.w_en.eq(inflight),
            rd_fifo.w_data.eq(Cat(rp.data, inflight_tag)),
        ]
        m.d.sync += [inflight.eq(rd_issue), inflight_tag.eq(rd_tag)]

        cf_idx = Signal(range(n + 1))   # column-feed reads issued
        cf_row = Signal(range(H))
        cf_col = Signal(range(W))
        block_inverse = Signal()        # direction of the block in COLS/OUT
        block_cols = Signal()           # ... and its results leave from COLS

        # FIFO to consumer: the column core (COLS) or the output stream (OUT)
        fr_re = rd_fifo.r_data[:w]
        fr_im = rd_fifo.r_data[w:2 * w]
        fr_first = rd_fifo.r_data[2 * w]
        fr_last = rd_fifo.r_data[2 * w + 1]
        with m.If(col_feed):
            m.d.comb += [
                cc.i.valid.eq(rd_fifo.r_rdy),
                cc.i.payload.re.eq(fr_re),
                cc.i.payload.im.eq(fr_im),
                cc.i.payload.inverse.eq(block_inverse),
                cc.i.payload.first.eq(fr_first),
                cc.i.payload.last.eq(fr_last),
                rd_fifo.r_en.eq(cc.i.ready),
            ]
        with m.Elif(out_reading):
            m.d.comb += [
                self.o.valid.eq(rd_fifo.r_rdy),
                self.o.payload.re.eq(fr_re),
                self.o.payload.im.eq(fr_im),
                self.o.payload.inverse.eq(block_inverse),
                self.o.payload.first.eq(fr_first),
                self.o.payload.last.eq(fr_last),
                rd_fifo.r_en.eq(self.o.ready),
            ]
        with m.If(block_cols):
            # column order: the column core's outputs as they are written
            # (never during OUT: such a block has none)
            m.d.comb += [
                self.o.valid.eq(w_col),
                self.o.payload.re.eq(col_data.re),
                self.o.payload.im.eq(col_data.im),
                self.o.payload.inverse.eq(block_inverse),
                self.o.payload.first.eq(co_cnt == 0),
                self.o.payload.last.eq(co_cnt == n - 1),
            ]
        dropped = Signal()
        m.d.comb += dropped.eq(block_cols & w_col & ~self.o.ready)
        sent = Signal(range(n + 1))
        with m.If(out_reading & self.o.valid & self.o.ready):
            m.d.sync += sent.eq(sent + 1)

        # -- main state machine -------------------------------------------------
        with m.If(w_row):
            m.d.sync += rows_written.eq(rows_written + 1)
            with m.If(rows_written == n - 1):
                m.d.sync += [rows_written.eq(0), rows_done.eq(1)]

        with m.FSM() as fsm:
            with m.State("IDLE"):
                with m.If(take | in_active | pending):
                    m.next = "ROWS"
            with m.State("ROWS"):
                with m.If(rows_done):
                    m.d.sync += [rows_done.eq(0), pending.eq(0), cf_idx.eq(0),
                                 cf_row.eq(0), cf_col.eq(0), block_inverse.eq(in_inverse),
                                 block_cols.eq(in_cols)]
                    m.next = "COLS"
            with m.State("COLS"):
                with m.If((cf_idx != n) & space):
                    m.d.comb += [rd_issue.eq(1), rd_addr.eq(Cat(cf_col, cf_row)),
                                 rd_tag.eq(Cat(cf_row == 0, cf_row == H - 1))]
                    m.d.sync += cf_idx.eq(cf_idx + 1)
                    with m.If(cf_row == H - 1):
                        m.d.sync += [cf_row.eq(0), cf_col.eq(cf_col + 1)]
                    with m.Else():
                        m.d.sync += cf_row.eq(cf_row + 1)
                with m.If((cf_idx == n) & ~inflight & ~rd_fifo.r_rdy):
                    m.next = "COL_DRAIN"
            with m.State("COL_DRAIN"):
                with m.If(w_col & (co_cnt == n - 1)):
                    m.d.sync += [out_idx.eq(0), sent.eq(0), block_cols.eq(0)]
                    with m.If(~block_cols):
                        m.next = "OUT"
                    with m.Elif(in_active | pending | take):
                        m.next = "ROWS"
                    with m.Else():
                        m.next = "IDLE"
            with m.State("OUT"):
                with m.If((out_idx != n) & space):
                    m.d.comb += [rd_issue.eq(1), rd_addr.eq(out_idx[:lw + lh]),
                                 rd_tag.eq(Cat(out_idx == 0, out_idx == n - 1))]
                    m.d.sync += out_idx.eq(out_idx + 1)
                with m.If((sent == n - 1) & self.o.valid & self.o.ready):
                    with m.If(in_active | pending | take):
                        m.next = "ROWS"
                    with m.Else():
                        m.next = "IDLE"
        m.d.comb += [
            idle.eq(fsm.ongoing("IDLE")),
            col_feed.eq(fsm.ongoing("COLS")),
            out_reading.eq(fsm.ongoing("OUT")),
            self.busy.eq(~idle | in_active),
        ]

        # sticky flags
        with m.If(self.clear):
            m.d.sync += [self.overflow.eq(0), self.framing_error.eq(0)]
        with m.Else():
            with m.If(cr.overflow | cc.overflow):
                m.d.sync += self.overflow.eq(1)
            with m.If(bad_frame | dropped | cr.framing_error | cc.framing_error):
                m.d.sync += self.framing_error.eq(1)
        m.d.comb += [cr.clear.eq(self.clear), cc.clear.eq(self.clear)]
        return m
