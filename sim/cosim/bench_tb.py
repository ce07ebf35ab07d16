# SPDX-License-Identifier: BSD-2-Clause
"""Speed of the cocotbext-axi-driven video path: AxiStreamSource and
AxiStreamSink on mosse_tracker's video ports, cocotb's clock, Python on
every clock. Parameters: lines, width, result (JSON path)."""

import json
import pathlib
import time

import cocotb
import numpy as np
from cocotb.clock import Clock
from cocotb.triggers import ClockCycles, RisingEdge
from cocotbext.axi import AxiStreamBus, AxiStreamFrame, AxiStreamSink, AxiStreamSource

from rtl.flow.simulators import cocotb_params
from rtl.spec import timing
from sim.video_io import frame_to_beat_ints

P = cocotb_params()


@cocotb.test()
async def cocotbext_stream_speed(dut):
    cocotb.start_soon(Clock(dut.aclk, timing.CLOCK_PERIOD_NS, unit="ns").start())
    for name in ("bram_patch_clk", "bram_coef_clk"):
        getattr(dut, name).value = 0
    dut.aresetn.value = 0
    src = AxiStreamSource(AxiStreamBus.from_prefix(dut, "s_axis_video"), dut.aclk, dut.aresetn,
                          reset_active_level=False, byte_lanes=1)
    snk = AxiStreamSink(AxiStreamBus.from_prefix(dut, "m_axis_video"), dut.aclk, dut.aresetn,
                        reset_active_level=False, byte_lanes=1)
    await ClockCycles(dut.aclk, 5)
    dut.aresetn.value = 1
    await ClockCycles(dut.aclk, 5)
    rng = np.random.default_rng(1)
    lines = rng.integers(0, 256, (P["lines"], P["width"], 3)).astype(np.uint8)
    beats = frame_to_beat_ints(lines)
    per_line = P["width"] // timing.PIXELS_PER_CLOCK
    t0 = time.perf_counter()
    n0 = 0
    cycles = 0

    async def count():
        nonlocal cycles
        while True:
            await RisingEdge(dut.aclk)
            cycles += 1

    cocotb.start_soon(count())
    for y in range(P["lines"]):
        row = beats[y * per_line:(y + 1) * per_line]
        await src.send(AxiStreamFrame(row, tuser=[int(y == 0)] + [0] * (per_line - 1)))
    for y in range(P["lines"]):
        f = await snk.recv(compact=False)
        assert list(f.tdata) == beats[y * per_line:(y + 1) * per_line]
    wall = time.perf_counter() - t0
    pathlib.Path(P["result"]).write_text(json.dumps(dict(cycles=cycles - n0, wall_s=wall,
                                                         cycles_per_s=(cycles - n0) / wall)))
