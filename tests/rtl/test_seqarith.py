# SPDX-License-Identifier: BSD-2-Clause
"""Sequential divider, square root and multiplier against exact integers."""

import math

import pytest
from amaranth.sim import Simulator

from rtl import seqdiv, seqmul
from rtl.seqdiv import SeqDivider
from rtl.seqmul import SeqMultiplier
from rtl.seqsqrt import SeqIsqrt


def run(dut, cases, inputs, output):
    """Start each case, wait for done, check the cycle count and collect results."""
    got = []

    async def bench(ctx):
        for case in cases:
            for name, v in zip(inputs, case):
                ctx.set(getattr(dut, name), v)
            ctx.set(dut.start, 1)
            await ctx.tick()
            ctx.set(dut.start, 0)
            cycles = 1
            while not ctx.get(dut.done):
                await ctx.tick()
                cycles += 1
                assert cycles < 1000
            assert cycles == dut.latency, (cycles, dut.latency)
            got.append(ctx.get(getattr(dut, output)))
            await ctx.tick()

    sim = Simulator(dut)
    sim.add_clock(1e-8)
    sim.add_testbench(bench)
    sim.run()
    return got


@pytest.mark.parametrize("nw,dw,qw", [(48, 29, 37), (96, 65, 63), (59, 43, 32), (8, 8, 12)])
def test_divider(nw, dw, qw, rng):
    dut = SeqDivider(nw, dw, qw)
    cases = [(int(rng.integers(0, 2 ** min(nw, 62))) << max(0, nw - 62), int(rng.integers(1, 2 ** min(dw, 62))) << max(0, dw - 62))
             for _ in range(12)]
    cases += [((1 << nw) - 1, 1), (0, 1), ((1 << nw) - 1, (1 << dw) - 1), (5, 0)]
    got = run(dut, cases, ("n", "d"), "q")
    for (n, d), q in zip(cases, got):
        want = (1 << qw) - 1 if d == 0 else seqdiv.model(n, d, qw)
        assert q == want, (n, d, q, want)


@pytest.mark.parametrize("w", [58, 87, 9])
def test_isqrt(w, rng):
    dut = SeqIsqrt(w)
    cases = [(int(rng.integers(0, 2 ** 62)) >> max(0, 62 - w),) for _ in range(10)]
    cases += [(0,), (1,), ((1 << w) - 1,), (((1 << (w // 2)) - 1) ** 2,)]
    got = run(dut, cases, ("v",), "r")
    for (v,), r in zip(cases, got):
        assert r == math.isqrt(v), (v, r)


@pytest.mark.parametrize("aw,bw,sg", [(29, 29, False), (43, 43, True), (13, 76, False), (8, 5, True)])
def test_multiplier(aw, bw, sg, rng):
    dut = SeqMultiplier(aw, bw, signed=sg)
    lo = (lambda w: -(1 << (w - 1))) if sg else (lambda w: 0)
    hi = (lambda w: (1 << (w - 1)) - 1) if sg else (lambda w: (1 << w) - 1)
    pick = lambda w: int(rng.integers(max(lo(w), -2**62), min(hi(w), 2**62)))
    cases = [(pick(aw), pick(bw)) for _ in range(10)]
    cases += [(lo(aw), lo(bw)), (hi(aw), hi(bw)), (lo(aw), hi(bw)), (0, hi(bw))]
    got = run(dut, cases, ("a", "b"), "p")
    for (a, b), p in zip(cases, got):
        assert p == seqmul.model(a, b), (a, b, p)


def test_bad_widths():
    with pytest.raises(ValueError, match="q_width=0"):
        SeqDivider(8, 8, 0)
    with pytest.raises(ValueError, match="width=1"):
        SeqIsqrt(1)
    with pytest.raises(ValueError, match="b_width=200"):
        SeqMultiplier(8, 200)
