# SPDX-License-Identifier: BSD-2-Clause
"""Skid buffer: nothing lost or duplicated under random valid/ready."""

import random

import pytest
from amaranth.sim import Simulator

from rtl.stream.skid import SkidBuffer
from tests.rtl.conftest import stream_source


def run(items, prng, idle, stall):
    dut = SkidBuffer(16)
    got, stamps = [], []
    cyc = [0]

    async def snk(ctx):
        while len(got) < len(items):
            assert cyc[0] < 20 * len(items) + 100, f"stuck at {len(got)}"
            rdy = prng.random() >= stall
            ctx.set(dut.o.ready, int(rdy))
            _, _, v, p = await ctx.tick().sample(dut.o.valid, dut.o.payload)
            cyc[0] += 1
            if v and rdy:
                got.append(p)
                stamps.append(cyc[0])

    sim = Simulator(dut)
    sim.add_clock(1e-8)
    sim.add_testbench(stream_source(dut.i, items, rng=prng, idle=idle))
    sim.add_testbench(snk)
    sim.run()
    return got, stamps


@pytest.mark.parametrize("idle,stall", [(0.0, 0.0), (0.3, 0.0), (0.0, 0.5), (0.4, 0.4), (0.0, 0.9)])
def test_order_preserved(idle, stall, rng):
    prng = random.Random(int(rng.integers(2 ** 32)))
    items = [prng.randrange(1 << 16) for _ in range(400)]
    got, stamps = run(items, prng, idle, stall)
    assert got == items
    if idle == 0 and stall == 0:
        assert stamps == list(range(stamps[0], stamps[0] + len(items)))
