# SPDX-License-Identifier: BSD-2-Clause
"""Window read-back from the big-window buffer, against extract_window."""

import numpy as np
import pytest
from amaranth import Module
from amaranth.lib.memory import Memory
from amaranth.sim import Simulator

from rtl.spec.params import FixedParams
from rtl.stream.window_model import extract_window
from rtl.window_reader import WindowReader

P = FixedParams(win_w=16, win_h=8, psr_exclude=5)


def big_buffer(grey, px, py, p):
    """What the capture leaves in the buffer: in-frame pixels of the big
    window, 0xEE (never read) elsewhere."""
    fh, fw = grey.shape
    buf = np.full((p.big_h, p.big_w), 0xEE, p.grey.dtype)
    bx, by = px - p.win_w, py - p.win_h
    for r in range(p.big_h):
        for c in range(p.big_w):
            y, x = by + r, bx + c
            if 0 <= x < fw and 0 <= y < fh:
                buf[r, c] = grey[y, x]
    return buf, bx, by


@pytest.mark.parametrize("pos,grey_bits", [((40, 20), 8), ((0, 0), 8), ((59, 29), 8),
                                           ((3, 28), 8), ((30, 1), 8), ((40, 20), 10),
                                           ((59, 1), 10)])
def test_windows_and_patch(pos, grey_bits, rng):
    fh, fw = 30, 60
    p = P.replace(grey_bits=grey_bits)
    grey = rng.integers(0, p.grey.max + 1, (fh, fw)).astype(p.grey.dtype)
    px, py = pos
    buf, bx, by = big_buffer(grey, px, py, p)
    dut = WindowReader(p)
    top = Module()
    top.submodules.dut = dut
    mem = Memory(shape=grey_bits, depth=p.big_w * p.big_h, init=[int(v) for v in buf.reshape(-1)])
    top.submodules.mem = mem
    rp = mem.read_port()
    top.d.comb += [rp.addr.eq(dut.mem_addr), rp.en.eq(dut.mem_en), dut.mem_data.eq(rp.data)]
    # the tracking window, update windows displaced by up to half a window,
    # and the patch
    reads = [(px, py, False), (px - 8, py + 3, False), (px + 7, py - 4, False), (px, py, True)]
    got = []

    async def bench(ctx):
        for cx, cy, patch in reads:
            for name, v in (("cx", cx), ("cy", cy), ("bx", bx), ("by", by), ("fw", fw), ("fh", fh),
                            ("patch", int(patch))):
                ctx.set(getattr(dut, name), v)
            ctx.set(dut.start, 1)
            await ctx.tick()
            ctx.set(dut.start, 0)
            pix = []
            while True:
                ctx.set(dut.o.ready, int(rng.random() < 0.7))
                _, _, v, rdy, pl = await ctx.tick().sample(dut.o.valid, dut.o.ready, dut.o.payload)
                if v and rdy:
                    pix.append((pl.grey, pl.first, pl.last))
                    if pl.last:
                        break
            got.append(pix)

    sim = Simulator(top)
    sim.add_clock(1e-8)
    sim.add_testbench(bench)
    sim.run()
    for (cx, cy, patch), pix in zip(reads, got):
        w, h = (p.patch_w, p.patch_h) if patch else (p.win_w, p.win_h)
        want = extract_window(grey, cx, cy, w, h)
        np.testing.assert_array_equal(np.array([q[0] for q in pix]).reshape(h, w), want)
        assert [q[1] for q in pix] == [int(k == 0) for k in range(w * h)]
