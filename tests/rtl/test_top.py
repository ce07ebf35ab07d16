# SPDX-License-Identifier: BSD-2-Clause
"""The top level in the Amaranth simulator: the register file resets to the
parameters, so a non-default ``FixedParams.grey_weights`` reaches the front
end's grey conversion after reset exactly as :func:`grey_model` computes it
with the same weights and grey width (the RTL and ``FixedTracker`` agree);
and the flat Vivado port names."""

import numpy as np
import pytest
from amaranth.sim import Simulator

from rtl.spec.params import FixedParams
from rtl.spec.regmap import by_name, registers
from rtl.stream.frontend_model import frame_lines
from rtl.stream.grey_model import grey_model
from rtl.top import MosseTracker

#: Weights summing above 256 (the saturation too), none the default.
P = FixedParams(win_w=8, win_h=8, psr_exclude=5, gauss_sigma=1.5, grey_weights=(90, 140, 60))
FW, FH = 32, 16


def test_flat_port_names():
    names = set(MosseTracker(P).signature.members)
    for prefix, members in (
            ("s_axis_video_", "tdata tvalid tready tuser tlast"),
            ("m_axis_video_", "tdata tvalid tready tuser tlast"),
            ("s_axi_ctrl_", "awaddr awvalid awready wdata wstrb wvalid wready bresp bvalid bready "
                            "araddr arvalid arready rdata rresp rvalid rready"),
            ("bram_coef_", "addr clk din dout en we rst"),
            ("bram_patch_", "addr clk din dout en we rst")):
        assert {prefix + n for n in members.split()} <= names
    assert {"aclk", "aresetn", "irq"} <= names
    assert len(names) == 3 + 10 + 17 + 14


@pytest.mark.parametrize("grey_bits", [8, 10])
def test_grey_weights_reset_from_params(grey_bits, rng):
    p = P.replace(grey_bits=grey_bits)
    dut = MosseTracker(p, max_width=64, max_height=32)
    frame = rng.integers(0, 256, (FH, FW, 3)).astype(np.uint8)
    want = grey_model(frame, p.grey_weights, grey_bits)
    assert not np.array_equal(want, grey_model(frame, grey_bits=grey_bits)), \
        "pick weights that matter"
    assert len(dut.frontend.big.payload.grey) == len(dut.core.big.payload.grey) == grey_bits
    fe = dut.frontend
    got = {}

    async def clock(ctx):
        while True:
            ctx.set(dut.aclk, 0)
            await ctx.delay(5e-9)
            ctx.set(dut.aclk, 1)
            await ctx.delay(5e-9)

    async def bench(ctx):
        async def tick(n=1):
            for _ in range(n):
                await ctx.posedge(dut.aclk)

        async def axi_read(addr):
            ctx.set(dut.s_axi_ctrl_araddr, addr)
            ctx.set(dut.s_axi_ctrl_arvalid, 1)
            await tick()
            ctx.set(dut.s_axi_ctrl_arvalid, 0)
            while not ctx.get(dut.s_axi_ctrl_rvalid):
                await tick()
            return ctx.get(dut.s_axi_ctrl_rdata)

        async def axi_write(addr, data):
            for n, v in (("awaddr", addr), ("wdata", data), ("wstrb", 0xF), ("awvalid", 1),
                         ("wvalid", 1)):
                ctx.set(getattr(dut, "s_axi_ctrl_" + n), v)
            await tick()
            ctx.set(dut.s_axi_ctrl_awvalid, 0)
            ctx.set(dut.s_axi_ctrl_wvalid, 0)
            while not ctx.get(dut.s_axi_ctrl_bvalid):
                await tick()
            await tick()

        ctx.set(dut.s_axi_ctrl_bready, 1)
        ctx.set(dut.s_axi_ctrl_rready, 1)
        ctx.set(dut.m_axis_video_tready, 1)
        await tick(2)
        ctx.set(dut.aresetn, 1)
        await tick()
        got["reg"] = await axi_read(by_name("GREY_WEIGHTS").offset)
        await axi_write(by_name("CONTROL").offset, 1)          # operate: capture
        for _ in range(3):                                     # sync, then a capture
            for line in frame_lines(frame):
                for k, (word, tuser) in enumerate(line):
                    ctx.set(dut.s_axis_video_tdata, word)
                    ctx.set(dut.s_axis_video_tuser, tuser)
                    ctx.set(dut.s_axis_video_tlast, k == len(line) - 1)
                    ctx.set(dut.s_axis_video_tvalid, 1)
                    await tick()
                    while not ctx.get(dut.s_axis_video_tready):
                        await tick()
            ctx.set(dut.s_axis_video_tvalid, 0)
            await tick(4 * P.big_w * P.big_h)
        got["done"] = True

    async def collect(ctx):
        pixels = got["pixels"] = []
        while "done" not in got:
            await ctx.posedge(dut.aclk)
            if ctx.get(fe.big.valid) and ctx.get(fe.big.ready):
                pixels.append(ctx.get(fe.big.payload))

    sim = Simulator(dut)
    sim.add_process(clock)
    sim.add_testbench(bench)
    sim.add_testbench(collect)
    sim.run()
    grey = by_name("GREY_WEIGHTS", registers(P))
    assert got["reg"] == grey.reset == 90 | 140 << 8 | 60 << 16
    pix = got["pixels"]
    assert pix, "no big-window pixel captured"
    # the big window is centred on the reset position (0, 0): its in-frame
    # part is the top-left win_w x win_h corner
    first = [k for k, q in enumerate(pix) if q.first]
    one = pix[first[0]:first[0] + P.win_w * P.win_h]
    assert [(q.row, q.col) for q in one] == [(P.win_h + y, P.win_w + x)
                                             for y in range(P.win_h) for x in range(P.win_w)]
    assert [q.grey for q in one] == [int(v) for v in want[:P.win_h, :P.win_w].flat]
    if grey_bits > 8:
        assert any(q.grey > 255 for q in one) and any(q.grey % 4 for q in one)
