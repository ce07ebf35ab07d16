# SPDX-License-Identifier: BSD-2-Clause
"""4 -> 1 width converter of the big-window capture.

The FIFO in front of it holds one *entry* per video beat that has cells of the
big window to send (or that carries a framing marker). This component emits
the selected lanes of each entry, lowest lane first, one a clock: an entry
with ``n`` selected lanes takes ``n`` clocks, and the next entry is taken in
the clock its last lane leaves, so there is no bubble between entries. A
marker entry (no lane selected) costs one clock.

A lane is a pixel's grey at step ``k = 0``; at ``k > 0`` it is the sum of the
grey pixels of one cell on one line (``docs/stream.md``, "Sampling step"), and
:class:`rtl.stream.decim.CellAccumulator` after this converter adds the lines
of a cell row. Each lane is as wide as its largest sum (:func:`lane_widths`),
so that no bit of an entry is constant. Every entry carries the ``line``
information that it needs (:func:`line_layout`); the converter passes it along
with each lane.

``first``/``last`` framing
--------------------------
``first`` is set on the first lane of an entry flagged ``first``; ``last`` on
the last lane of an entry flagged ``final``. In a frame whose height is not
known yet, the end of every big-window line might be the end of the capture
(the frame may end right after this line): such an entry is flagged
``maybe``, and its last lane is held back until the next entry shows whether
it was: ``end_prev`` on that entry makes it the ``last`` lane. An entry with
``abort_prev`` ends an abandoned capture: the held lane (if any) leaves
without ``last``, and ``abort`` pulses once every lane before the marker has
been taken on ``o``, before any lane after it is offered.
"""

from amaranth import Module, Mux, Signal
from amaranth.lib import data, stream, wiring
from amaranth.lib.wiring import In, Out

from ..spec.params import FixedParams, check_window, grey_format, ilog2, is_pow2

__all__ = ["PixelSerializer", "entry_layout", "big_layout", "line_layout", "pixel_layout",
           "check_decim_max", "k_shape", "lane_widths", "entry_lane", "pack_lanes"]

_GREY_BITS = FixedParams.grey_bits


def check_decim_max(v):
    """``decim_max`` as :class:`FixedParams` accepts it, else TypeError/ValueError."""
    if not isinstance(v, int) or isinstance(v, bool):
        raise TypeError(f"decim_max={v!r} must be an int")
    FixedParams(decim_max=v)     # the spec's own range and message
    return v


def k_shape(decim_max):
    """Shape of a log2 step ``0..decim_max`` (one bit at ``decim_max = 0``:
    no zero-width signals in the emitted Verilog)."""
    return range(decim_max + 1) if decim_max else 1


def big_layout(win_w, win_h, grey_bits=_GREY_BITS):
    """Payload of the big-window pixel stream (``grey`` is ``grey_bits`` wide)."""
    return data.StructLayout({
        "grey": grey_format(grey_bits).bits,
        "col": range(2 * win_w),
        "row": range(2 * win_h),
        "in_win": 1,
        "first": 1,
        "last": 1,
    })


def line_layout(decim_max=0):
    """What the cell accumulators do with an entry's line.

    ``k`` is the log2 step of the capture; ``sub_first``: the line is the
    first of its cell row (the column sums start afresh); ``emit``: the cell
    row is complete with this line (its last subrow, or the capture's last
    line), the cells' means leave on ``big``. At ``k = 0`` both are set on
    every line.
    """
    return data.StructLayout({"k": k_shape(decim_max), "sub_first": 1, "emit": 1})


def lane_widths(lanes=4, grey_bits=_GREY_BITS, decim_max=0):
    """Bits of each lane of an entry, lane 0 first.

    Lane ``j`` holds a cell of ``2**k`` lanes at every ``k`` with
    ``j < lanes >> k`` (``2**k <= lanes``), ``grey_bits + k`` bits; lane 0
    also the sums of cells wider than a beat, ``grey_bits + decim_max``
    bits. At ``decim_max = 0`` every lane is a grey.
    """
    gb, lk = grey_format(grey_bits).bits, ilog2(lanes)
    return [gb + (decim_max if j == 0 else
                  max(k for k in range(min(decim_max, lk) + 1) if j < lanes >> k))
            for j in range(lanes)]


def entry_lane(grey, p, widths):
    """Lane ``p`` of an entry's ``grey`` (the lanes from bit 0 up, ``widths`` bits each)."""
    off = sum(widths[:p])
    return grey[off:off + widths[p]]


def pack_lanes(values, widths):
    """An entry's ``grey`` as an int from the lanes' values (each must fit)."""
    out, off = 0, 0
    for v, wd in zip(values, widths):
        if not 0 <= v < 1 << wd:
            raise ValueError(f"lane value {v} does not fit {wd} bits")
        out |= v << off
        off += wd
    return out


def entry_layout(win_w, win_h, lanes=4, grey_bits=_GREY_BITS, decim_max=0):
    """One FIFO entry: the selected lanes of a beat and the framing flags.

    ``grey`` holds ``lanes`` values of :func:`lane_widths` bits (a pixel's
    grey, or a cell's sum over one line; :func:`entry_lane`); ``col`` is the
    big-window column of lane 0 modulo ``2 * win_w`` (lane ``p`` is at
    ``col + p``); ``mask`` selects the lanes to emit, ``win`` flags those
    inside the tracking window; ``line`` is :func:`line_layout`.
    """
    return data.StructLayout({
        "grey": sum(lane_widths(lanes, grey_bits, decim_max)),
        "mask": lanes,
        "win": lanes,
        "col": range(2 * win_w),
        "row": range(2 * win_h),
        "first": 1,
        "final": 1,
        "maybe": 1,
        "end_prev": 1,
        "abort_prev": 1,
        "line": line_layout(decim_max),
    })


def pixel_layout(win_w, win_h, grey_bits=_GREY_BITS, decim_max=0):
    """The converter's output: :func:`big_layout` with ``grey`` as wide as an
    entry's lane and the entry's ``line``."""
    return data.StructLayout({
        "grey": grey_format(grey_bits).bits + decim_max,
        "col": range(2 * win_w),
        "row": range(2 * win_h),
        "in_win": 1,
        "first": 1,
        "last": 1,
        "line": line_layout(decim_max),
    })


class PixelSerializer(wiring.Component):
    """Emit the selected lanes of each entry as one pixel per clock.

    Parameters
    ----------
    win_w, win_h : int
        Tracking window (powers of two from 8 to 1024).
    lanes : int
        Lanes per entry (power of two up to 8).
    grey_bits : int
        Grey width, 8 or 10 (``FixedParams.grey_bits``).
    decim_max : int
        Largest log2 step (``FixedParams.decim_max``, 0..6): lane 0 is
        ``grey_bits + decim_max`` bits wide (:func:`lane_widths`).

    Attributes
    ----------
    i : In(stream.Signature(entry_layout(win_w, win_h, lanes, grey_bits, decim_max)))
        Entries, typically straight from a FIFO.
    o : Out(stream.Signature(pixel_layout(win_w, win_h, grey_bits, decim_max)))
        Registered pixel stream.
    done : Out(1)
        Registered pulse, the clock after a pixel with ``last`` was taken.
    abort : Out(1)
        Registered pulse after an ``abort_prev`` entry was taken: the clock
        after one with ``o.ready`` high in which the last pixel before the
        entry was taken (or ``o`` was empty). No later entry is taken before
        the pulse, and no pixel of one offered on ``o`` before the clock
        after it.
    """

    #: Clocks from an entry offered on ``i`` (converter idle) to its first pixel on ``o``.
    LATENCY = 2

    def __init__(self, win_w=64, win_h=64, *, lanes=4, grey_bits=_GREY_BITS, decim_max=0):
        check_window("win_w", win_w)
        check_window("win_h", win_h)
        if not is_pow2(lanes) or lanes > 8:
            raise ValueError(f"lanes={lanes!r} must be a power of two up to 8")
        self._w, self._h, self._lanes = win_w, win_h, lanes
        self._grey_bits = grey_format(grey_bits).bits
        self._decim_max = check_decim_max(decim_max)
        super().__init__({
            "i": In(stream.Signature(entry_layout(win_w, win_h, lanes, grey_bits, decim_max))),
            "o": Out(stream.Signature(pixel_layout(win_w, win_h, grey_bits, decim_max))),
            "done": Out(1),
            "abort": Out(1),
        })

    @property
    def latency(self):
        """Clocks from an entry offered on ``i`` (converter idle) to its first
        pixel on ``o``."""
        return self.LATENCY

    @property
    def lane_widths(self):
        """Bits of each lane of an entry (:func:`lane_widths`)."""
        return lane_widths(self._lanes, self._grey_bits, self._decim_max)

    def elaborate(self, platform):
        m = Module()
        n = self._lanes
        widths = self.lane_widths
        cur = Signal(entry_layout(self._w, self._h, n, self._grey_bits, self._decim_max))
        rem = Signal(n)           # lanes of cur still to emit
        fresh = Signal()          # nothing of cur emitted yet
        ab_pend = Signal()        # an abort marker was taken, its pulse is due
        head = self.i.payload

        # Plain expressions rather than comb m.If trees: their `always @*`
        # blocks would start as X in Icarus when no input ever changes.
        # lowest remaining lane
        idx = Signal(range(n))
        sel = 0
        for p in reversed(range(n)):
            sel = Mux(rem[p], p, sel)
        m.d.comb += idx.eq(sel)
        lane = entry_lane(cur.grey, n - 1, widths)
        for p in reversed(range(n - 1)):
            lane = Mux(idx == p, entry_lane(cur.grey, p, widths), lane)
        onehot = Signal(n)
        m.d.comb += onehot.eq(1 << idx)
        only = Signal()
        m.d.comb += only.eq((rem & ~onehot) == 0)

        empty = rem == 0
        free = ~self.o.valid | self.o.ready      # the output register can load
        # the entries after an abort marker wait for its pulse, so that the
        # consumer sees the pulse between the two captures, and no second
        # marker comes before the first one's pulse
        go = free & ~ab_pend
        held = only & cur.maybe                  # is it the last? the next entry says
        emit = Signal()
        pop = Signal()
        last = Signal()
        m.d.comb += [
            emit.eq(~empty & go & (~held | self.i.valid)),
            pop.eq(self.i.valid & ~ab_pend & (empty | (free & only))),
            last.eq(Mux(held, head.end_prev, only & cur.final)),
            self.i.ready.eq(pop),
        ]

        with m.If(pop):
            m.d.sync += [cur.eq(head), rem.eq(head.mask), fresh.eq(1)]
        with m.Elif(emit):
            m.d.sync += [rem.eq(rem & ~onehot), fresh.eq(0)]

        o = self.o.payload
        with m.If(emit):
            m.d.sync += [
                self.o.valid.eq(1),
                o.grey.eq(lane),
                o.col.eq(cur.col + idx),
                o.row.eq(cur.row),
                o.in_win.eq(cur.win.bit_select(idx, 1)),
                o.first.eq(fresh & cur.first),
                o.last.eq(last),
                o.line.eq(cur.line),
            ]
        with m.Elif(self.o.ready):
            m.d.sync += self.o.valid.eq(0)

        # the pulse comes once the output register holds nothing from before
        # the marker (it is empty, or its pixel is taken this clock) and the
        # consumer is ready: it can take the pulse as it takes a pixel
        drained = ab_pend & self.o.ready
        m.d.sync += [
            self.done.eq(self.o.valid & self.o.ready & o.last),
            self.abort.eq(drained),
        ]
        with m.If(pop & head.abort_prev):
            m.d.sync += ab_pend.eq(1)
        with m.Elif(drained):
            m.d.sync += ab_pend.eq(0)
        return m
