# SPDX-License-Identifier: BSD-2-Clause
"""Peak search and PSR against peak_model / psr_model, reading the
exclusion square through a model of the IFFT's auxiliary port."""

import numpy as np
import pytest
from amaranth import Module
from amaranth.lib.memory import Memory
from amaranth.sim import Simulator

from rtl.spec.params import FixedParams
from rtl.peak import PeakPsr
from rtl.peak_model import displacement, peak_model, psr_model


def run(p, maps):
    dut = PeakPsr(p)
    results = []
    n = p.n_pixels
    for r in maps:
        m = Module()
        m.submodules.dut = dut = PeakPsr(p)
        mem = Memory(shape=2 * p.fft_width, depth=n,
                     init=[int(v) & ((1 << p.fft_width) - 1) for v in r.reshape(-1)])
        m.submodules.mem = mem
        rp = mem.read_port()
        m.d.comb += [rp.addr.eq(dut.aux_addr), rp.en.eq(dut.aux_en), dut.aux_data.eq(rp.data)]
        items = [{"re": int(r.flat[k]), "im": 7, "inverse": 1, "first": int(k == 0),
                  "last": int(k == n - 1)} for k in range(n)]
        got = {}

        async def bench(ctx, dut=dut, items=items, got=got):
            for it in items:
                ctx.set(dut.i.valid, 1)
                ctx.set(dut.i.payload, it)
                await ctx.tick().until(dut.i.ready)
            ctx.set(dut.i.valid, 0)
            while not ctx.get(dut.done):
                await ctx.tick()
            for f in ("peak", "px", "py", "dx", "dy", "psr"):
                got[f] = ctx.get(getattr(dut, f))

        sim = Simulator(m)
        sim.add_clock(1e-8)
        sim.add_testbench(bench)
        sim.run()
        results.append(got)
    return results


def maps_for(p, rng):
    h, w = p.win_h, p.win_w
    gauss = np.zeros((h, w), dtype=np.int64)
    yy, xx = np.meshgrid(np.arange(h), np.arange(w), indexing="ij")
    for cy, cx in ((3, w - 2), (h - 1, 0)):
        d2 = ((yy - cy + h // 2) % h - h // 2) ** 2 + ((xx - cx + w // 2) % w - w // 2) ** 2
        gauss = np.maximum(gauss, (np.exp(-d2 / 8.0) * 2 ** 24).astype(np.int64))
    noise = rng.integers(-2**18, 2**18, (h, w))
    tie = np.zeros((h, w), dtype=np.int64)
    tie[5, 3] = tie[2, 9] = 1000   # equal maxima: the earlier one wins
    full = rng.integers(-2**31, 2**31, (h, w))
    flat = np.full((h, w), 5, dtype=np.int64)
    return [gauss + noise, tie, full, flat, -np.abs(noise) - 10]


@pytest.mark.parametrize("shape", [(16, 16), (8, 32)])
def test_against_model(shape, rng):
    h, w = shape
    p = FixedParams(win_w=w, win_h=h, psr_exclude=5)
    maps = maps_for(p, rng)
    for r, got in zip(maps, run(p, maps)):
        py, px, peak = peak_model(r)
        psr, _ = psr_model(r, py, px, p)
        dx, dy = displacement(px, py, p)
        assert got == dict(peak=peak, px=px, py=py, dx=dx, dy=dy, psr=psr)


def test_default_window(rng):
    p = FixedParams()
    r = rng.integers(-2**20, 2**20, (64, 64))
    r[40, 60] = 2**24
    (got,) = run(p, [r])
    psr, _ = psr_model(r, 40, 60, p)
    assert got["psr"] == psr and (got["dx"], got["dy"]) == (-4, -24)
