# SPDX-License-Identifier: BSD-2-Clause
"""Update unit (A/B update and Hc division) against update_model and
divide_model, over a model coefficient store."""

import numpy as np
from amaranth import Module
from amaranth.lib.memory import Memory
from amaranth.sim import Simulator

from rtl.spec.fixed import to_object
from rtl.spec.gauss import gauss_table
from rtl.spec.params import FixedParams
from rtl.update import UpdateUnit
from rtl.update_model import divide_model, update_model

P = FixedParams(win_w=16, win_h=8, psr_exclude=5)
M64 = (1 << 64) - 1


def signed64(v):
    v = int(v) & M64
    return v - (1 << 64) if v >> 63 else v


def build(a_re, a_im, b, p=P):
    dut = UpdateUnit(p)
    m = Module()
    m.submodules.dut = dut
    mems = {}
    for name, arr in (("a_re", a_re), ("a_im", a_im), ("b", b), ("h_re", None), ("h_im", None)):
        init = [int(v) & M64 for v in arr.reshape(-1)] if arr is not None else []
        mem = Memory(shape=64, depth=p.n_coef, init=init)
        m.submodules[name] = mem
        rp, wp = mem.read_port(), mem.write_port()
        m.d.comb += [rp.addr.eq(dut.addr), wp.addr.eq(dut.addr)]
        mems[name] = mem
        if name in ("a_re", "a_im", "b"):
            m.d.comb += [getattr(dut, f"rd_{name}").eq(rp.data), wp.data.eq(getattr(dut, f"wd_{name}")),
                         wp.en.eq(dut.we_ab)]
        else:
            m.d.comb += [wp.data.eq(getattr(dut, f"wd_{name}")), wp.en.eq(dut.we_h)]
    return dut, m, mems


def read_mem(ctx, mem, p=P):
    return np.array([signed64(ctx.get(mem.data[k])) for k in range(p.n_coef)],
                    dtype=object).reshape(p.win_h, p.half_w)


def test_update_pass_bit_exact(rng):
    shape = (P.win_h, P.half_w)
    a_re = rng.integers(-2**60, 2**60, shape)
    a_im = rng.integers(-2**60, 2**60, shape)
    b = rng.integers(0, 2**50, shape)
    b[0, 1] = 0
    b[1, 0] = -(2**62)          # B' + reg <= 0 (with F = 0 there): Hc = 0, flagged
    a_re[2, 2] = -(2**63)       # extreme magnitude
    fr = rng.integers(-2**23, 2**23, (P.win_h, P.win_w))
    fi = rng.integers(-2**23, 2**23, (P.win_h, P.win_w))
    fr[3, 3], fi[3, 3] = 2**31 - 1, -2**31   # |F| beyond 1: B saturates
    fr[1, 0] = fi[1, 0] = 0
    dut, m, mems = build(a_re, a_im, b)
    n = P.n_pixels
    items = [{"re": int(fr.flat[k]), "im": int(fi.flat[k]), "inverse": 0, "first": int(k == 0),
              "last": int(k == n - 1)} for k in range(n)]
    res = {}
    flags = {"sat": 0, "div0": 0}

    async def bench(ctx):
        ctx.set(dut.start_update, 1)
        await ctx.tick()
        ctx.set(dut.start_update, 0)
        for it in items:
            ctx.set(dut.i.valid, 1)
            ctx.set(dut.i.payload, it)
            await ctx.tick().until(dut.i.ready)
        ctx.set(dut.i.valid, 0)
        while ctx.get(dut.busy):
            await ctx.tick()
        for name in ("a_re", "a_im", "b", "h_re", "h_im"):
            res[name] = read_mem(ctx, mems[name])

    async def watch(ctx):
        async for _, _, s, d in ctx.tick().sample(dut.coef_saturated, dut.div_by_zero):
            flags["sat"] |= s
            flags["div0"] |= d

    sim = Simulator(m)
    sim.add_clock(1e-8)
    sim.add_testbench(bench)
    sim.add_process(watch)
    sim.run()
    hw = P.half_w
    na, ni, nb, sat = update_model(to_object(a_re), to_object(a_im), to_object(b), fr[:, :hw],
                                   fi[:, :hw], gauss_table(P), P)
    hr, hi, div0 = divide_model(na, ni, nb, P)
    for name, want in (("a_re", na), ("a_im", ni), ("b", nb), ("h_re", hr), ("h_im", hi)):
        assert [int(x) for x in res[name].flat] == [int(x) for x in want.flat], name
    assert sat and flags["sat"] == 1
    assert div0 and flags["div0"] == 1


def test_derive_pass_bit_exact(rng):
    shape = (P.win_h, P.half_w)
    a_re = rng.integers(-2**62, 2**62, shape)
    a_im = rng.integers(-2**62, 2**62, shape)
    b = rng.integers(0, 2**62, shape)
    b[0, 0] = 1   # huge quotient: saturates
    dut, m, mems = build(a_re, a_im, b)
    res = {}

    async def bench(ctx):
        ctx.set(dut.start_derive, 1)
        await ctx.tick()
        ctx.set(dut.start_derive, 0)
        cycles = 1
        while ctx.get(dut.busy):
            await ctx.tick()
            cycles += 1
        res["cycles"] = cycles
        for name in ("h_re", "h_im", "a_re"):
            res[name] = read_mem(ctx, mems[name])

    sim = Simulator(m)
    sim.add_clock(1e-8)
    sim.add_testbench(bench)
    sim.run()
    hr, hi, _ = divide_model(to_object(a_re), to_object(a_im), to_object(b), P)
    assert [int(x) for x in res["h_re"].flat] == [int(x) for x in hr.flat]
    assert [int(x) for x in res["h_im"].flat] == [int(x) for x in hi.flat]
    assert [int(x) for x in res["a_re"].flat] == [int(x) for x in a_re.flat]  # untouched
    # the start clock, then every entry at the documented rate
    assert res["cycles"] == P.n_coef * dut.derive_cycles_per_entry + 1
