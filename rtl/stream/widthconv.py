# SPDX-License-Identifier: BSD-2-Clause
"""4 -> 1 width converter of the big-window capture.

The FIFO in front of it holds one *entry* per video beat that has pixels of the
big window (or that carries a framing marker). This component emits the
selected lanes of each entry, lowest lane first, one pixel a clock: an entry
with ``k`` selected lanes takes ``k`` clocks, and the next entry is taken in
the clock its last lane leaves, so there is no bubble between entries. A
marker entry (no lane selected) costs one clock.

``first``/``last`` framing
--------------------------
``first`` is set on the first lane of an entry flagged ``first``; ``last`` on
the last lane of an entry flagged ``final``. In a frame whose height is not
known yet, the end of every big-window line might be the end of the capture
(the frame may end right after this line): such an entry is flagged
``maybe``, and its last pixel is held back until the next entry shows whether
it was: ``end_prev`` on that entry makes it the ``last`` pixel. An entry with
``abort_prev`` ends an abandoned capture: the held pixel (if any) leaves
without ``last`` and ``abort`` pulses.
"""

from amaranth import Module, Mux, Signal, unsigned
from amaranth.lib import data, stream, wiring
from amaranth.lib.wiring import In, Out

from ..spec.params import FixedParams, check_window, grey_format, is_pow2

__all__ = ["PixelSerializer", "entry_layout", "big_layout"]

_GREY_BITS = FixedParams.grey_bits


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


def entry_layout(win_w, win_h, lanes=4, grey_bits=_GREY_BITS):
    """One FIFO entry: the selected pixels of a beat (``grey_bits`` each) and
    the framing flags.

    ``col`` is the big-window column of lane 0 modulo ``2 * win_w`` (lane
    ``p`` is at ``col + p``); ``mask`` selects the lanes to emit, ``win``
    flags those inside the tracking window.
    """
    return data.StructLayout({
        "grey": data.ArrayLayout(unsigned(grey_format(grey_bits).bits), lanes),
        "mask": lanes,
        "win": lanes,
        "col": range(2 * win_w),
        "row": range(2 * win_h),
        "first": 1,
        "final": 1,
        "maybe": 1,
        "end_prev": 1,
        "abort_prev": 1,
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

    Attributes
    ----------
    i : In(stream.Signature(entry_layout(win_w, win_h, lanes, grey_bits)))
        Entries, typically straight from a FIFO.
    o : Out(stream.Signature(big_layout(win_w, win_h, grey_bits)))
        Registered pixel stream.
    done : Out(1)
        Registered pulse, the clock after a pixel with ``last`` was taken.
    abort : Out(1)
        Registered pulse, the clock after an ``abort_prev`` entry was taken
        (every pixel of the abandoned capture has left for ``o`` by then).
    """

    #: Clocks from an entry offered on ``i`` (converter idle) to its first pixel on ``o``.
    LATENCY = 2

    def __init__(self, win_w=64, win_h=64, *, lanes=4, grey_bits=_GREY_BITS):
        check_window("win_w", win_w)
        check_window("win_h", win_h)
        if not is_pow2(lanes) or lanes > 8:
            raise ValueError(f"lanes={lanes!r} must be a power of two up to 8")
        self._w, self._h, self._lanes = win_w, win_h, lanes
        self._grey_bits = grey_format(grey_bits).bits
        super().__init__({
            "i": In(stream.Signature(entry_layout(win_w, win_h, lanes, grey_bits))),
            "o": Out(stream.Signature(big_layout(win_w, win_h, grey_bits))),
            "done": Out(1),
            "abort": Out(1),
        })

    @property
    def latency(self):
        """Clocks from an entry offered on ``i`` (converter idle) to its first
        pixel on ``o``."""
        return self.LATENCY

    def elaborate(self, platform):
        m = Module()
        n = self._lanes
        cur = Signal(entry_layout(self._w, self._h, n, self._grey_bits))
        rem = Signal(n)           # lanes of cur still to emit
        fresh = Signal()          # nothing of cur emitted yet
        head = self.i.payload

        # Plain expressions rather than comb m.If trees: their `always @*`
        # blocks would start as X in Icarus when no input ever changes.
        # lowest remaining lane
        idx = Signal(range(n))
        sel = 0
        for p in reversed(range(n)):
            sel = Mux(rem[p], p, sel)
        m.d.comb += idx.eq(sel)
        onehot = Signal(n)
        m.d.comb += onehot.eq(1 << idx)
        only = Signal()
        m.d.comb += only.eq((rem & ~onehot) == 0)

        empty = rem == 0
        free = ~self.o.valid | self.o.ready      # the output register can load
        held = only & cur.maybe                  # is it the last? the next entry says
        emit = Signal()
        pop = Signal()
        last = Signal()
        m.d.comb += [
            emit.eq(~empty & free & (~held | self.i.valid)),
            pop.eq(self.i.valid & (empty | (free & only))),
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
                o.grey.eq(cur.grey[idx]),
                o.col.eq(cur.col + idx),
                o.row.eq(cur.row),
                o.in_win.eq(cur.win.bit_select(idx, 1)),
                o.first.eq(fresh & cur.first),
                o.last.eq(last),
            ]
        with m.Elif(self.o.ready):
            m.d.sync += self.o.valid.eq(0)

        m.d.sync += [
            self.done.eq(self.o.valid & self.o.ready & o.last),
            self.abort.eq(pop & head.abort_prev),
        ]
        return m
