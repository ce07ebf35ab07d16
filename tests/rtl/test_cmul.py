# SPDX-License-Identifier: BSD-2-Clause
"""Correlation multiplier against cmul_model, with a model BRAM Hc: bit-exact
under idle inputs and output back-pressure, and at its full rate of one
sample every ``cycles_per_sample`` clocks."""

import numpy as np
import pytest
from amaranth import Module
from amaranth.lib.memory import Memory
from amaranth.sim import Simulator

from rtl.cmul import CorrelationMultiplier
from rtl.cmul_model import cmul_model
from rtl.spec.fixed import to_object
from rtl.spec.params import FixedParams

P = FixedParams(win_w=16, win_h=8, psr_exclude=5)
N = P.win_w * P.win_h


def _run(rng, idle, ready):
    """Two blocks through the unit, the source idle with probability
    ``idle`` after each sample and the sink ready with probability
    ``ready``; returns ``(hr, hi, blocks, outputs, clocks of the outputs)``."""
    dut = CorrelationMultiplier(P)
    m = Module()
    m.submodules.dut = dut
    # Hc of every magnitude class, including the symmetric saturation limits
    hr = rng.integers(-2**62, 2**62, (8, 9))
    hi = rng.integers(-2**40, 2**40, (8, 9))
    hr[0, 0], hi[0, 0] = 2**63 - 1, -(2**63 - 1)
    mr = Memory(shape=64, depth=P.n_coef, init=[int(v) & (2**64 - 1) for v in hr.reshape(-1)])
    mi = Memory(shape=64, depth=P.n_coef, init=[int(v) & (2**64 - 1) for v in hi.reshape(-1)])
    m.submodules.mr, m.submodules.mi = mr, mi
    rr, ri = mr.read_port(), mi.read_port()
    m.d.comb += [rr.addr.eq(dut.h_addr), ri.addr.eq(dut.h_addr), rr.en.eq(dut.h_en),
                 ri.en.eq(dut.h_en), dut.h_re.eq(rr.data), dut.h_im.eq(ri.data)]
    blocks = [(rng.integers(-2**31, 2**31, (8, 16)), rng.integers(-2**31, 2**31, (8, 16))),
              (rng.integers(-2**20, 2**20, (8, 16)), rng.integers(-2**20, 2**20, (8, 16)))]
    items = [{"re": int(fr.flat[k]), "im": int(fi.flat[k]), "inverse": 0, "first": int(k == 0),
              "last": int(k == N - 1)} for fr, fi in blocks for k in range(N)]
    out, when = [], []
    state = {"clock": 0, "first_in": None}

    async def src(ctx):
        for it in items:
            ctx.set(dut.i.valid, 1)
            ctx.set(dut.i.payload, it)
            await ctx.tick().until(dut.i.ready)
            if rng.random() < idle:
                ctx.set(dut.i.valid, 0)
                await ctx.tick()
        ctx.set(dut.i.valid, 0)

    async def snk(ctx):
        while len(out) < len(items):
            rdy = int(rng.random() < ready)
            ctx.set(dut.o.ready, rdy)
            _, _, iv, ir, v, pl = await ctx.tick().sample(dut.i.valid, dut.i.ready, dut.o.valid,
                                                         dut.o.payload)
            if iv and ir and state["first_in"] is None:
                state["first_in"] = state["clock"]
            if v and rdy:
                out.append((pl.re, pl.im, pl.inverse, pl.first, pl.last))
                when.append(state["clock"])
            state["clock"] += 1

    sim = Simulator(m)
    sim.add_clock(1e-8)
    sim.add_testbench(src)
    sim.add_testbench(snk)
    sim.run()
    return dut, hr, hi, blocks, out, np.array(when) - state["first_in"]


def _check(hr, hi, blocks, out):
    for b, (fr, fi) in enumerate(blocks):
        pr, pi, _ = cmul_model(fr, fi, to_object(hr), to_object(hi), P)
        chunk = out[b * N:(b + 1) * N]
        np.testing.assert_array_equal(np.array([c[0] for c in chunk]).reshape(8, 16), pr)
        np.testing.assert_array_equal(np.array([c[1] for c in chunk]).reshape(8, 16), pi)
        assert all(c[2] == 1 for c in chunk)
        assert [c[3] for c in chunk] == [int(k == 0) for k in range(N)]
        assert [c[4] for c in chunk] == [int(k == N - 1) for k in range(N)]


@pytest.mark.parametrize("idle, ready", [(0.2, 0.6), (0.5, 0.9), (0.0, 0.3), (0.0, 0.8)])
def test_bit_exact_with_idle_and_backpressure(rng, idle, ready):
    _, hr, hi, blocks, out, _ = _run(rng, idle, ready)
    _check(hr, hi, blocks, out)


def test_full_rate(rng):
    """Never idle, never stalled: a sample every ``cycles_per_sample``
    clocks, the first ``latency`` clocks after its input."""
    dut, hr, hi, blocks, out, when = _run(rng, 0.0, 1.0)
    _check(hr, hi, blocks, out)
    assert when[0] == dut.latency
    np.testing.assert_array_equal(np.diff(when), dut.cycles_per_sample)


def test_bad_params():
    with pytest.raises(TypeError, match="params must be FixedParams"):
        CorrelationMultiplier(params={"win_w": 16})
