# SPDX-License-Identifier: BSD-2-Clause
"""Harnesses of the video stream blocks: the skid buffer, the 4 -> 1 width
converter and the output ports of the front end.

Loss, duplication and order are checked with a *watched element*: an
``AnyConst`` position ``N`` in the input stream and an ``AnyConst`` value
``D``; the input beat at position ``N`` is assumed to carry ``D`` and the
output beat at position ``N`` is asserted to carry ``D``. As ``N`` and ``D``
are arbitrary, the output stream equals the input stream beat for beat: a
lost beat shifts every later one, a duplicated one too, and a reordering
puts some beat at a wrong position. Positions count modulo ``2**SEQ``,
which is sound while fewer than ``2**SEQ`` beats are inside the block (an
invariant bounds that to a handful).
"""

from amaranth import Cat, Mux, Signal, Value
from amaranth.asserts import AnyConst
from amaranth.hdl import Assert, Assume, Cover, Fragment
from amaranth.lib import data
from amaranth.lib.wiring import In

from ..spec.params import FixedParams
from ..stream.frontend import VideoFrontEnd
from ..stream.skid import SkidBuffer
from ..stream.widthconv import PixelSerializer, entry_lane
from .props import Harness, formal_module, free, handshake_rules, internal, past, popcount

__all__ = ["SkidHarness", "SerializerHarness", "FrontEndHarness", "SEQ"]

#: Width of the beat counters and of the watched position.
SEQ = 6


class SkidHarness(Harness):
    """Skid buffer: the AXI4-Stream rules on ``o``, every beat once, unchanged,
    in order, at most two beats inside.

    Parameters
    ----------
    dut : SkidBuffer or None
        The design under proof (a :class:`SkidBuffer` of ``width`` bits by
        default; the tests pass broken variants).
    width : int
        Payload width (98, the front end's, by default).
    """

    def __init__(self, dut=None, width=98):
        super().__init__()
        self.dut = SkidBuffer(width) if dut is None else dut
        self.width = width

    def elaborate(self, platform):
        m, pv = formal_module(self.cd)
        frag = Fragment.get(self.dut, platform)
        m.submodules.dut = frag
        i, o = self.dut.i, self.dut.o
        free(m, i.valid, i.payload, o.ready)
        handshake_rules(m, pv, i.valid, i.ready, i.payload, check=Assume, name="i")
        handshake_rules(m, pv, o.valid, o.ready, o.payload, check=Assert, name="o")

        n_in, n_out = Signal(SEQ), Signal(SEQ)
        with m.If(i.valid & i.ready):
            m.d.sync += n_in.eq(n_in + 1)
        with m.If(o.valid & o.ready):
            m.d.sync += n_out.eq(n_out + 1)
        watch, value = AnyConst(SEQ), AnyConst(self.width)
        with m.If(i.valid & (n_in == watch)):
            m.d.comb += Assume(Value.cast(i.payload) == value)
        with m.If(o.valid & (n_out == watch)):
            m.d.comb += Assert(Value.cast(o.payload) == value, "o: watched beat changed or moved")

        # invariants on the skid entry (no port shows it), so that
        # k-induction closes: the beats inside are o, then the spare
        spare_valid, spare = internal(frag, "spare_valid"), internal(frag, "spare")
        occupancy = Signal(SEQ)
        m.d.comb += [
            occupancy.eq(n_in - n_out),
            Assert(occupancy == o.valid + spare_valid, "beats in != beats out + beats inside"),
            Assert(~spare_valid | o.valid, "the spare is filled only behind the output"),
        ]
        with m.If(spare_valid & ((n_out + 1)[:SEQ] == watch)):
            m.d.comb += Assert(spare == value)

        m.d.comb += [
            Cover(o.valid & o.ready & (n_out == 3)),     # three beats through
            Cover(spare_valid & o.valid & o.ready),      # the skid entry in use, and drained
        ]
        return m


def _lane_of(mask, first, pos):
    """Per lane ``p``: ``mask[p]`` and the lane holds stream position ``pos``,
    the lanes of ``mask`` being positions ``first, first + 1, ...``, lowest
    lane first."""
    hits = []
    for p in range(len(mask)):
        rank = popcount(mask[:p]) if p else 0
        hits.append(mask[p] & ((first + rank)[:SEQ] == pos))
    return hits


class SerializerHarness(Harness):
    """4 -> 1 converter: the AXI4-Stream rules on ``o``; every selected lane
    of every entry comes out once, in order (lowest lane first, entry after
    entry) with its grey (or cell sum), column, row, window flag and its
    entry's line information; ``first``/``last`` as the module docstring of
    :mod:`rtl.stream.widthconv` states; ``abort`` once per ``abort_prev``
    entry, after every lane before it and before any lane after it.

    Parameters
    ----------
    dut : PixelSerializer or None
        Default ``PixelSerializer(8, 8, lanes=4, decim_max=FixedParams.decim_max)``
        (the smallest window: the logic does not depend on it beyond the
        column width; the lanes as wide as the front end's).
    """

    def __init__(self, dut=None):
        super().__init__()
        self.dut = (PixelSerializer(8, 8, lanes=4, decim_max=FixedParams.decim_max)
                    if dut is None else dut)

    def elaborate(self, platform):
        m, pv = formal_module(self.cd)
        frag = Fragment.get(self.dut, platform)
        m.submodules.dut = frag
        i, o = self.dut.i, self.dut.o
        head = i.payload
        lanes = len(head.mask)
        free(m, i.valid, i.payload, o.ready)
        handshake_rules(m, pv, i.valid, i.ready, i.payload, check=Assume, name="i")
        handshake_rules(m, pv, o.valid, o.ready, o.payload, check=Assert, name="o")
        # the front end never flags an entry both final and maybe (bottom row or not)
        m.d.comb += Assume(~(head.final & head.maybe))

        sel_in, n_out = Signal(SEQ), Signal(SEQ)    # selected lanes taken, pixels out
        take = i.valid & i.ready
        with m.If(take):
            m.d.sync += sel_in.eq(sel_in + popcount(head.mask))
        with m.If(o.valid & o.ready):
            m.d.sync += n_out.eq(n_out + 1)

        widths = self._widths = self.dut.lane_widths
        watch, grey = AnyConst(SEQ), AnyConst(max(widths))
        exp = Signal.like(o.payload, name="exp")     # what the watched pixel must carry
        await_last = Signal()                         # its `last` comes with the next entry
        top = Cat(*[head.mask[p + 1:].any() == 0 for p in range(lanes - 1)], 1)
        for p, hit in enumerate(_lane_of(head.mask, sel_in, watch)):
            with m.If(i.valid & hit):
                m.d.comb += Assume(entry_lane(head.grey, p, widths) == grey)
            with m.If(take & hit):
                m.d.sync += [
                    exp.grey.eq(grey), exp.col.eq(head.col + p), exp.row.eq(head.row),
                    exp.in_win.eq(head.win[p]),
                    exp.first.eq(head.first & (head.mask[:p] == 0 if p else 1)),
                    exp.last.eq(top[p] & head.final),
                    exp.line.eq(head.line),
                    await_last.eq(top[p] & head.maybe),
                ]
        with m.If(take & await_last):
            m.d.sync += [exp.last.eq(head.end_prev), await_last.eq(0)]
        with m.If(o.valid & (n_out == watch)):
            m.d.comb += [Assert(Value.cast(o.payload) == Value.cast(exp),
                                "o: watched pixel wrong, lost, duplicated or moved"),
                         Assert(~await_last)]

        self._invariants(m, frag, sel_in, n_out, watch, grey, exp, await_last)
        self._abort_rules(m, take & head.abort_prev, sel_in, n_out)
        m.d.comb += [
            Cover(o.valid & o.ready & (n_out == 4)),           # a whole entry through
            Cover(o.valid & o.ready & o.payload.last & (n_out == 5)),
        ]
        return m

    def _invariants(self, m, frag, sel_in, n_out, watch, grey, exp, await_last):
        """What the converter holds (``cur``, the lanes left ``rem``), tied to
        the scoreboard so that k-induction closes."""
        o = self.dut.o
        cur, rem, fresh = (internal(frag, n) for n in ("cur", "rem", "fresh"))
        # the flop is the Signal behind the component's layout View: view it again
        cur = data.View(self.dut.i.payload.shape(), cur)
        lanes = len(rem)
        inside = Signal(SEQ)
        m.d.comb += [
            inside.eq(sel_in - n_out),
            Assert(inside == popcount(rem) + o.valid, "lanes in != lanes out + lanes inside"),
            Assert((rem & ~cur.mask) == 0),
            Assert(~(cur.final & cur.maybe)),    # cur is a taken entry
        ]
        for p in range(lanes):
            for q in range(p + 1, lanes):
                # the lanes left are the upper ones of the entry
                m.d.comb += Assert(~rem[p] | ~cur.mask[q] | rem[q])
        m.d.comb += [Assert(~fresh | (rem == cur.mask)),
                     Assert(fresh | (rem == 0) | (rem != cur.mask))]
        top = Cat(*[cur.mask[p + 1:].any() == 0 for p in range(lanes - 1)], 1)
        in_cur = Signal()
        hits = _lane_of(rem, n_out + o.valid, watch)
        m.d.comb += in_cur.eq(Cat(*hits).any())
        for p, hit in enumerate(hits):
            with m.If(hit):
                m.d.comb += [
                    Assert(entry_lane(cur.grey, p, self._widths) == grey),
                    Assert(exp.col == (cur.col + p)[:len(exp.col)]),
                    Assert(exp.row == cur.row), Assert(exp.in_win == cur.win[p]),
                    Assert(exp.first == (cur.first & (cur.mask[:p] == 0 if p else 1))),
                    Assert(exp.line == cur.line),
                    Assert(await_last == (top[p] & cur.maybe)),
                    Assert(exp.last == (top[p] & cur.final)),
                ]
        m.d.comb += Assert(~await_last | in_cur)

    def _abort_rules(self, m, marker, sel_in, n_out):
        """``abort`` pulses once per marker, when the lanes taken before the
        marker have all left and none after it: the oldest marker outstanding
        (when no other is) is watched with the lane count at its taking."""
        o, pulse = self.dut.o, self.dut.abort
        out = Signal(2)          # markers taken whose pulse has not come
        seen = Signal()          # the watched marker's pulse is due
        at = Signal(SEQ)         # lanes taken before it
        m.d.sync += out.eq(out + marker - pulse)
        m.d.comb += [Assert(~pulse | (out != 0), "abort without a marker"),
                     Assert(~marker | (out == 0) | pulse,
                            "a marker taken before the last one's abort")]
        with m.If(marker & (out == 0)):
            m.d.sync += [seen.eq(1), at.eq(sel_in)]
        with m.If(pulse & seen):
            m.d.comb += Assert(n_out == at, "abort before the lanes in front of its marker left")
            m.d.sync += seen.eq(0)
        with m.If(seen & o.valid & o.ready):
            m.d.comb += Assert(n_out != at, "a lane after the marker left before its abort")
        m.d.comb += Cover(pulse & seen & (at != 0))     # an abort behind lanes


class FrontEndHarness(Harness):
    """Video front end: the AXI4-Stream rules on ``m_axis_video`` and on
    ``big``, every input free (controls included), ``s_axis_video`` assumed
    to keep the rules.

    The whole component is in the proof, elaborated small (16 x 4 frames, an
    8 x 8 window): the rule holds at its output stage (the skid buffer and
    the converter's output register) whatever the rest does.

    Parameters
    ----------
    dut : VideoFrontEnd or None
    """

    def __init__(self, dut=None):
        super().__init__()
        self.dut = VideoFrontEnd(16, 4, 8, 8) if dut is None else dut

    def elaborate(self, platform):
        m, pv = formal_module(self.cd)
        m.submodules.dut = dut = self.dut
        for _path, member, value in dut.signature.flatten(dut):
            if member.flow == In:
                free(m, value)
        vi, vo, big = dut.s_axis_video, dut.m_axis_video, dut.big
        handshake_rules(m, pv, vi.tvalid, vi.tready, [vi.tdata, vi.tuser, vi.tlast],
                        check=Assume, name="s_axis_video")
        handshake_rules(m, pv, vo.tvalid, vo.tready, [vo.tdata, vo.tuser, vo.tlast],
                        check=Assert, name="m_axis_video")
        # A soft reset restarts the capture stream ``big`` and, in the same clock, the
        # core that takes it (rtl/top.py resets both): the rule holds on ``big`` except
        # in the clock after a soft reset. The video port keeps it on every clock.
        reset_q = past(m, dut.soft_reset, "soft_reset_q")
        handshake_rules(m, pv & ~reset_q, big.valid, big.ready, big.payload, check=Assert,
                        name="big")
        m.d.comb += [
            Cover(vo.tvalid & vo.tready & vo.tlast),
            Cover(pv & ~vo.tready & vo.tvalid & ~vi.tready),   # back-pressure reaches the input
            Cover(big.valid & big.ready),
        ]
        return m
