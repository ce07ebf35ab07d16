# SPDX-License-Identifier: BSD-2-Clause
"""cocotb regression of the emitted R2^2SDF core against the bit-exact model.

Parameters arrive in ``COCOTB_PARAMS``: n, width, twiddle_width, rounding,
scaling, seed.
"""

import random

import cocotb
import numpy as np
from cocotb.triggers import ClockCycles, RisingEdge

from rtl.flow.simulators import cocotb_params
from cocotb_tests.tbutil import FftTB, pauses
from rtl.fft.model import fft1d

P = cocotb_params()


def TB(dut):
    def model(re, im, inverse):
        return fft1d(re, im, P["n"], width=P["width"], twiddle_width=P["twiddle_width"],
                     scaling=tuple(P["scaling"]), rounding=P["rounding"], inverse=inverse)
    return FftTB(dut, P["n"], P["width"], model)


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
    dut.m_axis_tready.value = 1
    t_in, t_out = tb.stamp_handshakes()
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
