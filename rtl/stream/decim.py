# SPDX-License-Identifier: BSD-2-Clause
"""Box decimation of the big-window capture by a power-of-two step
(:mod:`rtl.stream.decim_model`; ``docs/stream.md``, "Sampling step").

At step ``s = 2**k`` a window pixel is the rounded mean of an aligned cell
of ``s x s`` frame pixels. The sum is split where the data rate allows it:

* :func:`lane_sums`, horizontal, in the 4-lane domain before the beat FIFO:
  the lanes of a beat are summed into its cells (``k = 1``: two cells of two
  lanes; ``k >= 2``: one cell, accumulated over its ``s/4`` beats), so that
  a big-window line is at most ``2W`` values whatever ``k``, and the 4 -> 1
  converter is as busy per line as at ``k = 0``;
* :class:`CellAccumulator`, vertical, after the converter, one value a
  clock: ``2W`` column accumulators (a memory, one read-modify-write a
  clock) add the lines of a cell row, and the cell's mean
  ``(sum + (s*s >> 1)) >> 2k`` leaves on the last line of the row.

At ``k = 0`` both pass the grey through unchanged.
"""

from amaranth import Module, Mux, Signal, unsigned
from amaranth.lib import stream, wiring
from amaranth.lib.memory import Memory
from amaranth.lib.wiring import In, Out

from ..spec.params import FixedParams, check_window, grey_format, ilog2, is_pow2
from .widthconv import big_layout, check_decim_max, k_shape, lane_widths, pixel_layout

__all__ = ["lane_sums", "CellAccumulator"]

_GREY_BITS = FixedParams.grey_bits
_DECIM_MAX = FixedParams.decim_max


def by_k(k, values):
    """``values[k]`` as a chain of multiplexers (``values[-1]`` for any larger
    ``k``). Plain expressions, not a comb ``m.Switch``: Icarus would start
    its ``always @*`` block as X when none of its inputs ever changes."""
    out = values[-1]
    for kk in reversed(range(len(values) - 1)):
        out = Mux(k == kk, values[kk], out)
    return out


def lane_sums(m, k, grey, sel, win, cell_start, step, *, lanes=4, grey_bits=_GREY_BITS,
              decim_max=_DECIM_MAX, name="cells"):
    """Sum the grey lanes of a beat into the cells of step ``2**k``, in ``m``.

    A cell is ``2**k`` lanes when ``2**k <= lanes`` (``lanes >> k`` cells in
    the beat, cell ``j`` in output lane ``j``), else one cell of ``2**k / lanes``
    beats: output lane 0 is then the running sum of the cell up to and
    including this beat (restarted where ``cell_start`` is set), so that the
    beat that ends the cell (or the line) carries the cell's whole sum.
    Combinational from the inputs to the outputs; the running sum is a
    register (``<name>_acc``) that takes the beat when ``step`` is high.

    Logic in the caller's module rather than a component, and one signal
    per output lane: the outputs go straight into the FIFO entry, and a
    multi-bit port would be a net some of whose bits are duplicates of
    others (lane 0's flags are the beat's), which Yosys reads under their
    other name, and ``verilator -Wall`` reports the port's as unused.

    Parameters
    ----------
    m : Module
    k : Value
        The step of the beat's capture, ``0..decim_max``.
    grey : Value
        Grey of lane ``p`` in bits ``[grey_bits*(p+1)-1:grey_bits*p]``
        (:class:`rtl.stream.grey.GreyLanes`).
    sel, win : Value, ``lanes`` bits
        Lanes to send / inside the tracking window. Every lane of a cell has
        the same flags (windows are whole cells); a cell's flags are those
        of its lowest lane.
    cell_start : Value
        Lane 0 is the first pixel of a cell.
    step : Value
        The beat is taken: the running sum moves on.
    lanes : int
        Pixels per beat, a power of two up to 8.
    grey_bits, decim_max : int
        ``FixedParams.grey_bits`` and ``.decim_max`` (0..6); a sum is at
        most ``grey_bits + decim_max`` bits.
    name : str
        Prefix of the signals made here.

    Returns
    -------
    (sums, mask, win) : three lists of ``lanes`` Signals
        Per output lane (``<name>_sum<j>``, ``_mask<j>``, ``_win<j>``): the
        cell's sum (:func:`rtl.stream.widthconv.lane_widths` bits), whether
        to send it, whether it is inside the tracking window.
    """
    if not is_pow2(lanes) or lanes > 8:
        raise ValueError(f"lanes={lanes!r} must be a power of two up to 8")
    gb = grey_format(grey_bits).bits
    dmax = check_decim_max(decim_max)
    n, lk = lanes, ilog2(lanes)
    # levels of the adder tree: level l holds the sums of 2**l lanes
    levels = [[grey[gb * p:gb * (p + 1)] for p in range(n)]]
    for lv in range(1, min(dmax, lk) + 1):
        prev = levels[-1]
        sums = []
        for j in range(len(prev) // 2):
            t = Signal(gb + lv, name=f"{name}_sum{lv}_{j}")
            m.d.comb += t.eq(prev[2 * j] + prev[2 * j + 1])
            sums.append(t)
        levels.append(sums)
    run = None
    if dmax > lk:
        # cells wider than a beat: the running sum of the cell so far
        acc = Signal(gb + dmax, name=f"{name}_acc")
        run = Signal(gb + dmax, name=f"{name}_run")
        m.d.comb += run.eq(Mux(cell_start, 0, acc) + levels[lk][0])
        with m.If(step):
            m.d.sync += acc.eq(run)
    out = ([], [], [])
    widths = lane_widths(n, gb, dmax)
    for j in range(n):
        vals, masks, wins = [], [], []
        for kk in range(dmax + 1):
            if kk <= lk:
                inside = j < n >> kk
                vals.append(levels[kk][j] if inside else 0)
            else:
                inside = j == 0
                vals.append(run if inside else 0)
            lane = min(j << kk, n - 1)
            masks.append(sel[lane] if inside else 0)
            wins.append(win[lane] if inside else 0)
        for lst, what, width, vs in zip(out, ("sum", "mask", "win"), (widths[j], 1, 1),
                                        (vals, masks, wins)):
            v = by_k(k, vs)
            # a lane is exactly as wide as its largest sum: no constant bit
            assert what != "sum" or len(v) == width, (j, len(v), width)
            t = Signal(width, name=f"{name}_{what}{j}")
            m.d.comb += t.eq(v)
            lst.append(t)
    return out


class CellAccumulator(wiring.Component):
    """Add the lines of each cell row and send the cells' rounded means.

    Takes the converter's pixels (:func:`rtl.stream.widthconv.pixel_layout`:
    a cell's sum over one line, its column and row in cells, and the line's
    ``k``, ``sub_first``, ``emit``), one a clock. Column ``c``'s accumulator
    is word ``c`` of a ``2W``-word memory: ``sub_first`` writes the sum,
    other lines add it (read in the clock the pixel is taken, written the
    next; a read of the word being written sees the new value, so the same
    column on back-to-back clocks is fine). On an ``emit`` line the mean
    ``(acc + (s*s >> 1)) >> 2k`` leaves on ``o`` with the pixel's flags.

    A ``last`` pixel on a line that does not ``emit`` (a frame of unknown
    height ended on that line, inside a cell row) is followed by a *flush*:
    the row's partial cells, read from the accumulators from the capture's
    first column to that pixel's, leave as if the line had been an ``emit``
    line (``in_win`` from the column and row; input held meanwhile).
    ``first`` leaves on the first pixel sent after a pixel flagged
    ``first``.

    Parameters
    ----------
    win_w, win_h : int
        Tracking window (powers of two from 8 to 1024).
    grey_bits : int
        8 or 10.
    decim_max : int
        Largest ``k`` (0..6); an accumulator is ``grey_bits + 2*decim_max`` bits.

    Attributes
    ----------
    i : In(stream.Signature(pixel_layout(win_w, win_h, grey_bits, decim_max)))
    o : Out(stream.Signature(big_layout(win_w, win_h, grey_bits)))
        Registered.
    abort_in : In(1)
        The converter's ``abort`` pulse: every pixel of the abandoned
        capture has been taken on ``i``, none after it is offered yet. At
        most one until the ``abort`` pulse: ``i.ready`` is low from the
        clock after it to the pulse, and the converter's next pulse waits
        for ``i.ready`` (:class:`rtl.stream.widthconv.PixelSerializer`).
    done : Out(1)
        Registered pulse, the clock after a pixel with ``last`` was taken on ``o``.
    abort : Out(1)
        Registered pulse once every pixel taken before ``abort_in`` has been
        taken on ``o``, before any pixel taken after it.
    """

    #: Clocks from a pixel's transfer on ``i`` to its mean on ``o``.
    LATENCY = 2

    def __init__(self, win_w=64, win_h=64, *, grey_bits=_GREY_BITS, decim_max=_DECIM_MAX):
        check_window("win_w", win_w)
        check_window("win_h", win_h)
        self._w, self._h = win_w, win_h
        self._gb = grey_format(grey_bits).bits
        self._dmax = check_decim_max(decim_max)
        super().__init__({
            "i": In(stream.Signature(pixel_layout(win_w, win_h, grey_bits, decim_max))),
            "o": Out(stream.Signature(big_layout(win_w, win_h, grey_bits))),
            "abort_in": In(1),
            "done": Out(1),
            "abort": Out(1),
        })

    @property
    def latency(self):
        """Clocks from a pixel's transfer on ``i`` to its mean on ``o`` (output free)."""
        return self.LATENCY

    @property
    def acc_bits(self):
        """Width of a column accumulator: the sum of ``4**decim_max`` greys."""
        return self._gb + 2 * self._dmax

    def elaborate(self, platform):
        m = Module()
        w, h = self._w, self._h
        lay = pixel_layout(w, h, self._gb, self._dmax)
        m.submodules.mem = mem = Memory(shape=unsigned(self.acc_bits), depth=2 * w, init=[])
        wp = mem.write_port()
        rp = mem.read_port(transparent_for=(wp,))
        i, o = self.i, self.o

        adv = Signal()         # stage S moves on: the output register can load
        take = Signal()
        flushing = Signal()    # sending a partial cell row; input held
        ab_pend = Signal()     # abort_in seen, its pixels still inside
        drained = Signal()     # ... and now gone: the pulse
        s_valid = Signal()
        m.d.comb += [
            adv.eq(~o.valid | o.ready),
            i.ready.eq(adv & ~flushing & ~ab_pend),
            take.eq(i.valid & i.ready),
            drained.eq(ab_pend & adv & ~s_valid & ~flushing),
        ]
        nxt = self._source(m, lay, take, adv, flushing)

        # -- stage S: the pixel and its column's accumulator --
        s = Signal(lay)
        with m.If(adv):
            m.d.sync += [s_valid.eq(take | flushing), s.eq(nxt)]
        value = Signal(self.acc_bits)
        m.d.comb += [
            rp.addr.eq(nxt.col), rp.en.eq(adv),
            value.eq(Mux(s.line.sub_first, s.grey, rp.data + s.grey)),
            wp.addr.eq(s.col), wp.data.eq(value), wp.en.eq(adv & s_valid),
        ]
        # the rounded mean: one adder, then the k-th slice
        ks = range(self._dmax + 1)
        # no carry out: a cell's sum is at most 4**k * (2**grey_bits - 1)
        rounded = Signal(self.acc_bits)
        m.d.comb += rounded.eq(value + by_k(s.line.k, [(1 << 2 * kk) >> 1 for kk in ks]))
        mean = by_k(s.line.k, [rounded[2 * kk:2 * kk + self._gb] for kk in ks])
        op = o.payload
        with m.If(adv):
            m.d.sync += o.valid.eq(s_valid & s.line.emit)
        # the payload loads with a pixel only, and holds the last one
        # otherwise (no toggling on the lines that add to the sums)
        with m.If(adv & s_valid & s.line.emit):
            m.d.sync += [
                op.grey.eq(mean), op.col.eq(s.col), op.row.eq(s.row),
                op.in_win.eq(s.in_win), op.first.eq(s.first), op.last.eq(s.last),
            ]

        # -- status: an abort leaves once nothing from before it is inside --
        m.d.sync += [self.done.eq(o.valid & o.ready & op.last), self.abort.eq(drained)]
        with m.If(drained):
            m.d.sync += ab_pend.eq(0)
        with m.If(self.abort_in):
            m.d.sync += ab_pend.eq(1)
        return m

    def _source(self, m, lay, take, adv, flushing):
        """What enters stage S: the pixel taken, or the next flushed cell.
        Keeps the capture's first column and the pending ``first`` (a
        capture abandoned before it leaves needs no care: the next one's
        first pixel is flagged ``first`` too)."""
        w, h = self._w, self._h
        p = self.i.payload
        c0 = Signal(range(2 * w))      # column of the capture's first cell
        want_first = Signal()          # the capture's first pixel is still to send
        fl_col = Signal(range(2 * w))
        fl_end = Signal(range(2 * w))
        fl_row = Signal(range(2 * h))
        fl_k = Signal(k_shape(self._dmax))
        nxt = Signal(lay)
        pending_first = p.first | want_first
        fl_last = fl_col == fl_end
        fl_win = ((fl_col >= w // 2) & (fl_col < w // 2 + w)
                  & (fl_row >= h // 2) & (fl_row < h // 2 + h))
        m.d.comb += [
            nxt.grey.eq(Mux(flushing, 0, p.grey)),
            nxt.col.eq(Mux(flushing, fl_col, p.col)),
            nxt.row.eq(Mux(flushing, fl_row, p.row)),
            nxt.in_win.eq(Mux(flushing, fl_win, p.in_win)),
            nxt.first.eq(Mux(flushing, want_first, pending_first & p.line.emit)),
            nxt.last.eq(Mux(flushing, fl_last, p.last)),
            nxt.line.k.eq(Mux(flushing, fl_k, p.line.k)),
            nxt.line.sub_first.eq(~flushing & p.line.sub_first),
            nxt.line.emit.eq(flushing | p.line.emit),
        ]
        with m.If(take):
            m.d.sync += want_first.eq(pending_first & ~p.line.emit)
            with m.If(p.first):
                m.d.sync += c0.eq(p.col)
            with m.If(p.last & ~p.line.emit):
                m.d.sync += [flushing.eq(1), fl_col.eq(Mux(p.first, p.col, c0)),
                             fl_end.eq(p.col), fl_row.eq(p.row), fl_k.eq(p.line.k)]
        with m.If(adv & flushing):
            m.d.sync += [fl_col.eq(fl_col + 1), want_first.eq(0)]
            with m.If(fl_last):
                m.d.sync += flushing.eq(0)
        return nxt
