"""cocotb regression of the emitted R2^2SDF core against the bit-exact model.

Parameters arrive in ``COCOTB_PARAMS``: n, width, twiddle_width, rounding,
scaling, seed.
"""

import itertools
import random

import cocotb
import numpy as np
from cocotb.clock import Clock
from cocotb.triggers import ClockCycles, RisingEdge
from cocotbext.axi import AxiStreamBus, AxiStreamFrame, AxiStreamSink, AxiStreamSource

from cocotb_tests.harness import cocotb_params
from rtl.fft.model import fft1d

P = cocotb_params()


def pauses(kind, rng):
    """Idle / back-pressure pattern generators."""
    if kind == "none":
        return None
    if kind == "random":
        return (rng.random() < 0.35 for _ in itertools.count())
    if kind == "bursty":
        return itertools.cycle([0] * 13 + [1] * 7)
    if kind == "alternate":
        return itertools.cycle([1, 0])
    raise ValueError(kind)


class TB:
    def __init__(self, dut):
        self.dut = dut
        self.n = P["n"]
        self.w = P["width"]
        cocotb.start_soon(Clock(dut.clk, 10, unit="ns").start())
        self.source = AxiStreamSource(AxiStreamBus.from_prefix(dut, "s_axis"), dut.clk, dut.rst,
                                      byte_lanes=1)
        self.sink = AxiStreamSink(AxiStreamBus.from_prefix(dut, "m_axis"), dut.clk, dut.rst,
                                  byte_lanes=1)

    async def reset(self):
        self.dut.rst.value = 1
        self.dut.clear.value = 0
        await ClockCycles(self.dut.clk, 3)
        self.dut.rst.value = 0
        await RisingEdge(self.dut.clk)

    def pack(self, re, im):
        mask = (1 << self.w) - 1
        return [(int(a) & mask) | ((int(b) & mask) << self.w) for a, b in zip(re, im)]

    def unpack(self, words):
        mask = (1 << self.w) - 1
        half = 1 << (self.w - 1)
        re = [((x & mask) ^ half) - half for x in words]
        im = [(((x >> self.w) & mask) ^ half) - half for x in words]
        return np.array(re), np.array(im)

    def model(self, re, im, inverse):
        return fft1d(re, im, self.n, width=self.w, twiddle_width=P["twiddle_width"],
                     scaling=tuple(P["scaling"]), rounding=P["rounding"], inverse=inverse)

    async def run(self, re, im, inverse):
        for t in range(re.shape[0]):
            await self.source.send(AxiStreamFrame(self.pack(re[t], im[t]),
                                                  tuser=[int(inverse)] * self.n))
        x, y, over = self.model(re, im, inverse)
        for t in range(re.shape[0]):
            frame = await self.sink.recv(compact=False)
            assert len(frame.tdata) == self.n, f"transform {t}: {len(frame.tdata)} samples"
            gr, gi = self.unpack(frame.tdata)
            np.testing.assert_array_equal(gr, x[t], err_msg=f"re of transform {t}")
            np.testing.assert_array_equal(gi, y[t], err_msg=f"im of transform {t}")
            assert all(u == int(inverse) for u in frame.tuser)
        return over


def vectors(n, w, rng):
    m = (1 << (w - 1)) - 1
    rows = [
        rng.integers(-m // 2, m // 2, n), rng.integers(-m // 2, m // 2, n),
        np.array([m] + [0] * (n - 1)),                       # impulse
        np.full(n, -m - 1),                                   # DC, full negative scale
        np.array([m if k % 2 == 0 else -m - 1 for k in range(n)]),  # alternating sign
        rng.choice([m, -m - 1], n),                           # maximum magnitude
    ]
    re = np.array(rows, dtype=np.int64)
    im = np.array([np.roll(r, 3) for r in rows], dtype=np.int64)
    return re, im


@cocotb.test()
@cocotb.parametrize(idle=["none", "random", "bursty"], backpressure=["none", "random", "alternate"],
                    inverse=[False, True])
async def transforms_bit_exact(dut, idle, backpressure, inverse):
    rng = np.random.default_rng(P["seed"])
    prng = random.Random(P["seed"])
    tb = TB(dut)
    await tb.reset()
    tb.source.set_pause_generator(pauses(idle, prng))
    tb.sink.set_pause_generator(pauses(backpressure, prng))
    re, im = vectors(tb.n, tb.w, rng)
    await tb.run(re, im, inverse)


@cocotb.test()
async def latency_back_to_back(dut):
    """With no idle and no back-pressure the first output leaves exactly
    ``latency`` clocks after the first input and the stream never gaps."""
    tb = TB(dut)
    await tb.reset()
    n = tb.n
    rng = np.random.default_rng(P["seed"] + 1)
    re = rng.integers(-1000, 1000, (4, n))
    im = rng.integers(-1000, 1000, (4, n))
    t_in, t_out = [], []
    cycle = 0
    dut.m_axis_tready.value = 1

    async def watch():
        nonlocal cycle
        while True:
            await RisingEdge(dut.clk)
            cycle += 1
            if dut.s_axis_tvalid.value and dut.s_axis_tready.value:
                t_in.append(cycle)
            if dut.m_axis_tvalid.value and dut.m_axis_tready.value:
                t_out.append(cycle)

    cocotb.start_soon(watch())
    await tb.run(re, im, False)
    assert t_out[0] - t_in[0] == P["latency"], (t_out[0] - t_in[0], P["latency"])
    assert t_in == list(range(t_in[0], t_in[0] + 4 * n))
    assert t_out == list(range(t_out[0], t_out[0] + 4 * n))


@cocotb.test()
async def overflow_flag(dut):
    tb = TB(dut)
    await tb.reset()
    n, w = tb.n, tb.w
    m = (1 << (w - 1)) - 1
    re = np.zeros((1, n), dtype=np.int64)
    im = np.zeros((1, n), dtype=np.int64)
    # (M, M) at in-place position 9 before the first twiddle stage (see the model tests)
    q, h = n // 4, n // 2
    for idx, (a, b) in {1: (m, m), 1 + h: (-m - 1, -m - 1), 1 + q: (-m - 1, m),
                        1 + q + h: (m, -m - 1)}.items():
        re[0, idx], im[0, idx] = a, b
    over = await tb.run(re, im, False)
    await ClockCycles(dut.clk, 2)
    assert int(dut.overflow.value) == int(over)
    assert over, "the vector should overflow"
    dut.clear.value = 1
    await RisingEdge(dut.clk)
    dut.clear.value = 0
    await RisingEdge(dut.clk)
    assert int(dut.overflow.value) == 0
