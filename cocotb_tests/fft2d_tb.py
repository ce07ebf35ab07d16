# SPDX-License-Identifier: BSD-2-Clause
"""cocotb regression of the emitted 2-D transform against the bit-exact model.

Parameters (``COCOTB_PARAMS``): w, h, width, twiddle_width, rounding, seed,
latency, block_period.
"""

import random

import cocotb
import numpy as np

from rtl.flow.simulators import cocotb_params
from cocotb_tests.tbutil import FftTB, pauses
from rtl.fft.model import fft2d

P = cocotb_params()


class _Params:
    def __init__(self):
        self.win_w, self.win_h = P["w"], P["h"]
        self.fft_width, self.twiddle_width = P["width"], P["twiddle_width"]
        self.row_scaling = (1,) * (P["w"].bit_length() - 1)
        self.col_scaling = (1,) * (P["h"].bit_length() - 1)
        self.fft_rounding = P["rounding"]


def TB(dut):
    mp = _Params()
    h, w = P["h"], P["w"]

    def model(re, im, inverse):
        xs, ys, over = [], [], False
        for r, i in zip(re, im):
            x, y, o = fft2d(r.reshape(h, w), i.reshape(h, w), mp, inverse=inverse)
            xs.append(x.reshape(-1))
            ys.append(y.reshape(-1))
            over |= o
        return np.array(xs), np.array(ys), over

    return FftTB(dut, w * h, P["width"], model)


def blocks(rng):
    n = P["w"] * P["h"]
    m = (1 << (P["width"] - 1)) - 1
    rows = [rng.integers(-m // 4, m // 4, n),
            np.array([m] + [0] * (n - 1)),
            np.full(n, -m - 1),
            rng.choice([m // 2, -m // 2], n)]
    re = np.array(rows, dtype=np.int64)
    im = np.array([np.roll(r, 5) for r in rows], dtype=np.int64)
    return re, im


@cocotb.test()
@cocotb.parametrize(pattern=[("none", "none"), ("random", "random"), ("bursty", "alternate")],
                    inverse=[False, True])
async def blocks_bit_exact(dut, pattern, inverse):
    rng = np.random.default_rng(P["seed"])
    prng = random.Random(P["seed"])
    tb = TB(dut)
    await tb.reset()
    tb.source.set_pause_generator(pauses(pattern[0], prng))
    tb.sink.set_pause_generator(pauses(pattern[1], prng))
    re, im = blocks(rng)
    await tb.run(re, im, inverse)


@cocotb.test()
async def cycles_per_block(dut):
    """An isolated block's first output leaves ``latency`` clocks after its
    first input; back-to-back blocks start ``block_period`` clocks apart."""
    tb = TB(dut)
    await tb.reset()
    rng = np.random.default_rng(P["seed"] + 7)
    n = P["w"] * P["h"]
    re = rng.integers(-1000, 1000, (2, n))
    im = rng.integers(-1000, 1000, (2, n))
    t_in, t_out = tb.stamp_handshakes()
    await tb.run(re, im, False)
    assert t_out[0] - t_in[0] == P["latency"], (t_out[0] - t_in[0], P["latency"])
    assert t_in[n] - t_in[0] == P["block_period"], (t_in[n] - t_in[0], P["block_period"])
    dut._log.info("%dx%d: latency %d clocks, block period %d clocks", P["w"], P["h"],
                  P["latency"], P["block_period"])
