# SPDX-License-Identifier: BSD-2-Clause
"""Coefficient and patch stores: the PS port's layout, strobes and
read-only parts, against rtl.spec.layout."""

import numpy as np
import pytest
from amaranth.sim import Simulator

from rtl.coef_store import CoefStore
from rtl.spec.params import FixedParams
from rtl.patch_store import PatchStore
from rtl.spec import layout

P = FixedParams(win_w=16, win_h=8, psr_exclude=5)


def test_ps_writes_pl_reads_and_back(rng):
    dut = CoefStore(P)
    vals = {part: rng.integers(-2**63, 2**63 - 1, (P.win_h, P.half_w), endpoint=True)
            for part in (layout.PART_A_RE, layout.PART_A_IM, layout.PART_B)}
    got_pl, got_ps = {}, {}

    async def bench(ctx):
        async def wr(addr, word, we=0xF):
            ctx.set(dut.bram.addr, addr)
            ctx.set(dut.bram.din, word)
            ctx.set(dut.bram.we, we)
            ctx.set(dut.bram.en, 1)
            await ctx.tick("coef")
            ctx.set(dut.bram.en, 0)
            ctx.set(dut.bram.we, 0)

        async def rd(addr):
            ctx.set(dut.bram.addr, addr)
            ctx.set(dut.bram.en, 1)
            await ctx.tick("coef")
            ctx.set(dut.bram.en, 0)
            return ctx.get(dut.bram.dout)

        for addr, word in layout.coef_words(vals[0], vals[1], vals[2], P):
            await wr(addr, word)
        # the PL port sees them
        for k in (0, 5, P.n_coef - 1):
            ctx.set(dut.pl_addr, k)
            await ctx.tick()
            got_pl[k] = (ctx.get(dut.pl_rd_a_re), ctx.get(dut.pl_rd_a_im), ctx.get(dut.pl_rd_b))
        # the PL writes Hc; the PS reads it; PS writes to Hc are ignored
        ctx.set(dut.pl_addr, 3)
        ctx.set(dut.pl_wd_h_re, -12345)
        ctx.set(dut.pl_we_h_re, 1)
        await ctx.tick()
        ctx.set(dut.pl_we_h_re, 0)
        v, u = divmod(3, P.half_w)
        a = layout.coef_address(u, v, layout.PART_H_RE, 0, P)
        await wr(a, 0x55555555)
        got_ps["h"] = (await rd(a), await rd(a + 4))
        # byte strobes on a writable part
        a = layout.coef_address(1, 1, layout.PART_B, 1, P)
        await wr(a, 0xAABBCCDD)
        await wr(a, 0x11223344, we=0b1010)
        got_ps["strb"] = await rd(a)
        # reserved parts and addresses past the last entry read 0
        got_ps["reserved"] = await rd(layout.coef_address(0, 0, 3, 0, P))
        got_ps["past"] = await rd(64 * P.n_coef)
        got_ps["back"] = [await rd(addr) for addr, _ in layout.coef_words(vals[0], vals[1], vals[2], P)[:12]]

    sim = Simulator(dut)
    sim.add_clock(1e-8)
    sim.add_clock(1.3e-8, domain="coef")
    sim.add_testbench(bench)
    sim.run()
    for k, (ar, ai, b) in got_pl.items():
        v, u = divmod(k, P.half_w)
        assert (ar, ai, b) == (int(vals[0][v, u]), int(vals[1][v, u]), int(vals[2][v, u]))
    assert got_ps["h"] == ((-12345) & 0xFFFFFFFF, 0xFFFFFFFF)
    assert got_ps["strb"] == 0x11BB33DD
    assert got_ps["reserved"] == 0 and got_ps["past"] == 0
    assert got_ps["back"] == [w for _, w in layout.coef_words(vals[0], vals[1], vals[2], P)[:12]]


@pytest.mark.parametrize("grey_bits", [8, 10])
def test_patch_store(grey_bits, rng):
    p = P.replace(grey_bits=grey_bits)
    dut = PatchStore(p)
    g = p.grey
    patch = rng.integers(0, g.max + 1, (p.patch_h, p.patch_w)).astype(g.dtype)
    patch[0, :2] = g.max          # the top bits of a pixel do not spill into the next
    words = []

    async def bench(ctx):
        for k, v in enumerate(patch.reshape(-1)):
            ctx.set(dut.pl_addr, k)
            ctx.set(dut.pl_data, int(v))
            ctx.set(dut.pl_we, 1)
            await ctx.tick()
        ctx.set(dut.pl_we, 0)
        for i in range(layout.patch_word_count(p)):
            ctx.set(dut.bram.addr, 4 * i)
            ctx.set(dut.bram.en, 1)
            ctx.set(dut.bram.we, 0xF)  # writes from the PS are ignored
            ctx.set(dut.bram.din, 0xDEADBEEF)
            await ctx.tick("patch")
            ctx.set(dut.bram.en, 0)
            words.append(ctx.get(dut.bram.dout))

    sim = Simulator(dut)
    sim.add_clock(1e-8)
    sim.add_clock(1.7e-8, domain="patch")
    sim.add_testbench(bench)
    sim.run()
    assert words == [w for _, w in layout.patch_words(patch, p)]
    back = layout.patch_from_words(lambda a: words[a // 4], p)
    np.testing.assert_array_equal(back, patch)
    assert back.dtype == np.dtype(g.dtype)
    if grey_bits == 10:
        # two pixels a word in 16-bit little-endian halves
        assert words[0] == int(patch[0, 0]) | int(patch[0, 1]) << 16 == 1023 | 1023 << 16
    assert dut.address_bits == (layout.patch_aperture(p) - 1).bit_length()
