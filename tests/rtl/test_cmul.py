# SPDX-License-Identifier: BSD-2-Clause
"""Correlation multiplier against cmul_model, with a model BRAM Hc."""

import numpy as np
from amaranth import Module
from amaranth.lib.memory import Memory
from amaranth.sim import Simulator

from rtl.cmul import CorrelationMultiplier
from rtl.cmul_model import cmul_model
from rtl.spec.fixed import to_object
from rtl.spec.params import FixedParams


def test_bit_exact_with_backpressure(rng):
    p = FixedParams(win_w=16, win_h=8, psr_exclude=5)
    dut = CorrelationMultiplier(p)
    m = Module()
    m.submodules.dut = dut
    # Hc of every magnitude class, including the symmetric saturation limits
    hr = rng.integers(-2**62, 2**62, (8, 9))
    hi = rng.integers(-2**40, 2**40, (8, 9))
    hr[0, 0], hi[0, 0] = 2**63 - 1, -(2**63 - 1)
    mr = Memory(shape=64, depth=p.n_coef, init=[int(v) & (2**64 - 1) for v in hr.reshape(-1)])
    mi = Memory(shape=64, depth=p.n_coef, init=[int(v) & (2**64 - 1) for v in hi.reshape(-1)])
    m.submodules.mr, m.submodules.mi = mr, mi
    rr, ri = mr.read_port(), mi.read_port()
    m.d.comb += [rr.addr.eq(dut.h_addr), ri.addr.eq(dut.h_addr), rr.en.eq(dut.h_en),
                 ri.en.eq(dut.h_en), dut.h_re.eq(rr.data), dut.h_im.eq(ri.data)]
    blocks = [(rng.integers(-2**31, 2**31, (8, 16)), rng.integers(-2**31, 2**31, (8, 16))),
              (rng.integers(-2**20, 2**20, (8, 16)), rng.integers(-2**20, 2**20, (8, 16)))]
    n = 128
    items = [{"re": int(fr.flat[k]), "im": int(fi.flat[k]), "inverse": 0, "first": int(k == 0),
              "last": int(k == n - 1)} for fr, fi in blocks for k in range(n)]
    out = []

    async def src(ctx):
        for it in items:
            ctx.set(dut.i.valid, 1)
            ctx.set(dut.i.payload, it)
            await ctx.tick().until(dut.i.ready)
            if rng.random() < 0.2:
                ctx.set(dut.i.valid, 0)
                await ctx.tick()
        ctx.set(dut.i.valid, 0)

    async def snk(ctx):
        while len(out) < len(items):
            rdy = int(rng.random() < 0.6)
            ctx.set(dut.o.ready, rdy)
            _, _, v, pl = await ctx.tick().sample(dut.o.valid, dut.o.payload)
            if v and rdy:
                out.append((pl.re, pl.im, pl.inverse, pl.first, pl.last))

    sim = Simulator(m)
    sim.add_clock(1e-8)
    sim.add_testbench(src)
    sim.add_testbench(snk)
    sim.run()
    for b, (fr, fi) in enumerate(blocks):
        pr, pi, _ = cmul_model(fr, fi, to_object(hr), to_object(hi), p)
        chunk = out[b * n:(b + 1) * n]
        np.testing.assert_array_equal(np.array([c[0] for c in chunk]).reshape(8, 16), pr)
        np.testing.assert_array_equal(np.array([c[1] for c in chunk]).reshape(8, 16), pi)
        assert all(c[2] == 1 for c in chunk)
        assert [c[3] for c in chunk] == [int(k == 0) for k in range(n)]
