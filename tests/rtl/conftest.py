# SPDX-License-Identifier: BSD-2-Clause
"""Amaranth-simulator helpers shared by the stream-component tests."""

import pytest
from amaranth.sim import Simulator


def stream_source(port, items, *, rng=None, idle=0.0, taken=None):
    """A testbench that pushes ``items`` into the stream ``port`` in order,
    with an idle clock before an item while ``rng.random() < idle`` (no draw
    when ``idle`` is 0), calling ``taken()`` after each handshake."""
    async def src(ctx):
        for it in items:
            while rng is not None and idle and rng.random() < idle:
                ctx.set(port.valid, 0)
                await ctx.tick()
            ctx.set(port.valid, 1)
            ctx.set(port.payload, it)
            await ctx.tick().until(port.ready)
            if taken is not None:
                taken()
        ctx.set(port.valid, 0)
    return src


def simulate_stream(dut, items, *, rng=None, idle=0.0, stall=0.0,
                    fields=("re", "im", "first", "last", "inverse"), n_out=None, extra=(),
                    after=None, max_cycles=None):
    """Push ``items`` into ``dut.i`` (random idle cycles), take ``n_out``
    beats from ``dut.o`` (random back-pressure).

    Returns
    -------
    out : list of tuples of the payload ``fields``
    t_in, t_out : clock numbers of every input and output handshake
    """
    n_out = len(items) if n_out is None else n_out
    limit = max_cycles or (50 * max(len(items), n_out) + 20000)
    out, t_in, t_out, cyc = [], [], [], [0]

    async def clock(ctx):
        while True:
            await ctx.tick()
            cyc[0] += 1

    async def snk(ctx):
        while len(out) < n_out:
            assert cyc[0] < limit, f"only {len(out)} of {n_out} outputs after {limit} clocks"
            rdy = not (rng is not None and stall and rng.random() < stall)
            ctx.set(dut.o.ready, int(rdy))
            _, _, v, p = await ctx.tick().sample(dut.o.valid, dut.o.payload)
            if v and rdy:
                out.append(tuple(getattr(p, f) for f in fields))
                t_out.append(cyc[0] - 1)
        ctx.set(dut.o.ready, 0)
        if after:
            await after(ctx)

    sim = Simulator(dut)
    sim.add_clock(1e-8)
    sim.add_process(clock)
    sim.add_testbench(stream_source(dut.i, items, rng=rng, idle=idle,
                                    taken=lambda: t_in.append(cyc[0] - 1)))
    sim.add_testbench(snk)
    for b in extra:
        sim.add_testbench(b)
    sim.run()
    return out, t_in, t_out


@pytest.fixture
def stream_sim():
    return simulate_stream
