# SPDX-License-Identifier: BSD-2-Clause
"""The two halves of the box decimation (rtl/stream/decim.py) on their own in
the Amaranth simulator: the lane sums of a beat, and the converter followed
by the cell accumulator on random entries (column sums, means, the flush of
a partial cell row, ``first``, and ``big_abort`` in order with the pixels,
one per marker, under back-pressure)."""

import random

import pytest
from amaranth import Cat, Module, Signal
from amaranth.lib import wiring
from amaranth.sim import Simulator

from rtl.stream.decim import CellAccumulator, lane_sums
from rtl.stream.widthconv import PixelSerializer, lane_widths, pack_lanes
from tests.rtl.conftest import stream_source

W, H, GB, DMAX = 8, 8, 8, 4


def lane_ref(k, grey, sel, win, cell_start, acc):
    """(sums, mask, win_o, running sum after the beat) of :func:`lane_sums`;
    the running sum is kept at every ``k``, used above 4 lanes a cell."""
    n = len(grey)
    run = ((0 if cell_start else acc) + sum(grey)) % (1 << (GB + DMAX))   # a sum's width
    if 1 << k <= n:
        c = 1 << k
        sums = [sum(grey[j * c:(j + 1) * c]) for j in range(n // c)] + [0] * (n - n // c)
        mask = [sel[j * c] for j in range(n // c)] + [0] * (n - n // c)
        wins = [win[j * c] for j in range(n // c)] + [0] * (n - n // c)
        return sums, mask, wins, run
    return [run] + [0] * (n - 1), [sel[0]] + [0] * (n - 1), [win[0]] + [0] * (n - 1), run


class LaneSums(wiring.Component):
    """:func:`lane_sums` with ports, for the test."""

    def __init__(self):
        super().__init__({"k": wiring.In(range(DMAX + 1)), "grey": wiring.In(4 * GB),
                          "sel": wiring.In(4), "win": wiring.In(4), "cell_start": wiring.In(1),
                          "step": wiring.In(1), "sums": wiring.Out(4 * (GB + DMAX)),
                          "mask": wiring.Out(4), "win_o": wiring.Out(4)})

    def elaborate(self, platform):
        m = Module()
        sums, mask, win = lane_sums(m, self.k, self.grey, self.sel, self.win, self.cell_start,
                                    self.step, lanes=4, grey_bits=GB, decim_max=DMAX)
        lanes = [Signal(GB + DMAX, name=f"sum{j}") for j in range(4)]
        m.d.comb += [t.eq(v) for t, v in zip(lanes, sums)]
        m.d.comb += [self.sums.eq(Cat(*lanes)), self.mask.eq(Cat(*mask)),
                     self.win_o.eq(Cat(*win))]
        return m


def test_lane_sums(rng):
    prng = random.Random(int(rng.integers(2 ** 32)))
    dut = LaneSums()
    beats = []
    for _ in range(300):
        k = prng.randrange(DMAX + 1)
        beats.append(dict(k=k, grey=[prng.randrange(256) for _ in range(4)],
                          sel=[prng.randrange(2) for _ in range(4)],
                          win=[prng.randrange(2) for _ in range(4)],
                          cell_start=int(prng.random() < 0.3), step=int(prng.random() < 0.8)))

    async def bench(ctx):
        acc = 0
        for b in beats:
            ctx.set(dut.k, b["k"])
            ctx.set(dut.grey, sum(g << (GB * p) for p, g in enumerate(b["grey"])))
            ctx.set(dut.sel, sum(v << p for p, v in enumerate(b["sel"])))
            ctx.set(dut.win, sum(v << p for p, v in enumerate(b["win"])))
            ctx.set(dut.cell_start, b["cell_start"])
            ctx.set(dut.step, b["step"])
            sums, mask, wins, new = lane_ref(b["k"], b["grey"], b["sel"], b["win"],
                                             b["cell_start"], acc)
            got = ctx.get(dut.sums)
            lanes = [(got >> ((GB + DMAX) * j)) & ((1 << (GB + DMAX)) - 1) for j in range(4)]
            assert lanes == sums, b
            assert ctx.get(dut.mask) == sum(v << p for p, v in enumerate(mask))
            assert ctx.get(dut.win_o) == sum(v << p for p, v in enumerate(wins))
            await ctx.tick()
            if b["step"]:
                acc = new

    sim = Simulator(dut)
    sim.add_clock(1e-8)
    sim.add_testbench(bench)
    sim.run()


class Chain(wiring.Component):
    """PixelSerializer -> CellAccumulator, as in the front end."""

    def __init__(self):
        self.ser = PixelSerializer(W, H, grey_bits=GB, decim_max=DMAX)
        self.acc = CellAccumulator(W, H, grey_bits=GB, decim_max=DMAX)
        super().__init__({"i": wiring.In(self.ser.i.signature.flip()),
                          "o": wiring.Out(self.acc.o.signature)})

    def elaborate(self, platform):
        m = Module()
        m.submodules.ser, m.submodules.acc = self.ser, self.acc
        wiring.connect(m, wiring.flipped(self.i), self.ser.i)
        wiring.connect(m, self.ser.o, self.acc.i)
        wiring.connect(m, self.acc.o, wiring.flipped(self.o))
        m.d.comb += self.acc.abort_in.eq(self.ser.abort)
        return m


def random_entries(prng, n):
    out = []
    for _ in range(n):
        mask = 0 if prng.random() < 0.25 else prng.randrange(1, 16)
        flag = prng.choice(["none"] * 4 + ["first", "final", "maybe", "maybe"])
        sub_first = int(prng.random() < 0.4)
        out.append({
            "grey": [prng.randrange(1 << wd) for wd in lane_widths(4, GB, DMAX)], "mask": mask,
            "win": prng.randrange(16) & mask, "col": prng.randrange(2 * W),
            "row": prng.randrange(2 * H), "first": int(flag == "first"),
            "final": int(flag == "final"), "maybe": int(flag == "maybe"),
            "end_prev": int(prng.random() < 0.4), "abort_prev": int(prng.random() < 0.2),
            "line": {"k": prng.randrange(DMAX + 1), "sub_first": sub_first,
                     "emit": int(prng.random() < 0.5)},
        })
    return out


def serializer_ref(entries):
    """The converter's pixels (sum, col, row, in_win, first, last, k,
    sub_first, emit) and, per abort, the number of pixels before it."""
    out, aborts, pend = [], [], None
    for e in entries:
        if pend is not None:
            out[pend] = out[pend][:5] + (e["end_prev"],) + out[pend][6:]
            pend = None
        if e["abort_prev"]:
            aborts.append(len(out))
        lanes = [p for p in range(4) if e["mask"] >> p & 1]
        ln = e["line"]
        for n, p in enumerate(lanes):
            out.append((e["grey"][p], (e["col"] + p) % (2 * W), e["row"], e["win"] >> p & 1,
                        int(e["first"] and n == 0), int(e["final"] and n == len(lanes) - 1),
                        ln["k"], ln["sub_first"], ln["emit"]))
        if lanes and e["maybe"]:
            pend = len(out) - 1
    if pend is not None:
        out = out[:pend]
    return out, aborts


def accumulator_ref(pixels):
    """The accumulator's output per converter pixel: a list (per input pixel)
    of the big pixels it sends, flushes included. Sums wrap at the
    accumulator's width and means at the grey's (random entries add any
    number of lines)."""
    acc = [0] * (2 * W)
    c0, want_first, sent = 0, False, []
    mod = 1 << (GB + 2 * DMAX)
    def mean(total, k):
        return (((total + ((1 << 2 * k) >> 1)) % mod) >> 2 * k) % (1 << GB)

    for g, col, row, inw, first, last, k, sub_first, emit in pixels:
        acc[col] = (g if sub_first else acc[col] + g) % mod
        pend = first or want_first
        if first:
            c0 = col
        here = []
        if emit:
            here.append((mean(acc[col], k), col, row, inw, int(pend), last))
            want_first = False
        else:
            want_first = pend
            if last:
                c = c0
                while True:
                    win = W // 2 <= c < W // 2 + W and H // 2 <= row < H // 2 + H
                    here.append((mean(acc[c], k), c, row, int(win), int(want_first),
                                 int(c == col)))
                    want_first = False
                    if c == col:
                        break
                    c = (c + 1) % (2 * W)
        sent.append(here)
    return sent


@pytest.mark.parametrize("idle,stall", [(0.0, 0.0), (0.0, 0.6), (0.3, 0.3)])
def test_accumulator_after_converter(idle, stall, rng):
    prng = random.Random(int(rng.integers(2 ** 32)))
    entries = random_entries(prng, 400)
    dut = Chain()
    got, trace = [], []
    state = {"fed": 0, "cycle": 0}

    async def snk(ctx):
        quiet = 0
        while quiet < 60:
            assert state["cycle"] < 30000, "stuck"
            rdy = int(prng.random() >= stall)
            ctx.set(dut.o.ready, rdy)
            _, _, v, p, d, a = await ctx.tick().sample(dut.o.valid, dut.o.payload,
                                                       dut.acc.done, dut.acc.abort)
            state["cycle"] += 1
            trace.append((len(got), d, a))
            if v and rdy:
                got.append(tuple(int(x) for x in (p.grey, p.col, p.row, p.in_win, p.first,
                                                  p.last)))
            quiet = quiet + 1 if state["fed"] == len(entries) and not v else 0

    sim = Simulator(dut)
    sim.add_clock(1e-8)
    widths = lane_widths(4, GB, DMAX)
    sim.add_testbench(stream_source(
        dut.i, [dict(e, grey=pack_lanes(e["grey"], widths)) for e in entries], rng=prng,
        idle=idle, taken=lambda: state.update(fed=state["fed"] + 1)))
    sim.add_testbench(snk)
    sim.run()
    pixels, aborts = serializer_ref(entries)
    sent = accumulator_ref(pixels)
    want = [x for s in sent for x in s]
    assert got == want and len(want) > 100
    # per abort, the big pixels sent before it: those of the converter's
    # pixels before its marker, flushes included
    before = [sum(len(s) for s in sent[:n]) for n in aborts]
    assert [n for n, _, a in trace if a] == before
    assert [n for n, d, _ in trace if d] == [i + 1 for i, x in enumerate(want) if x[5]]
    flushes = sum(1 for p in pixels if p[5] and not p[8])
    assert sum(x[4] for x in want) > 3 and flushes > 2 and len(aborts) > 10, \
        "the entries must exercise first, flushes and aborts"


def test_bad_parameters():
    with pytest.raises(ValueError, match="decim_max=9"):
        CellAccumulator(8, 8, decim_max=9)
    with pytest.raises(TypeError, match="decim_max"):
        lane_sums(Module(), 0, 0, 0, 0, 0, 0, decim_max=1.0)
    with pytest.raises(ValueError, match="lanes"):
        lane_sums(Module(), 0, 0, 0, 0, 0, 0, lanes=3)
    assert CellAccumulator(8, 8, grey_bits=10, decim_max=3).acc_bits == 16
