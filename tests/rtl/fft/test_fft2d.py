# SPDX-License-Identifier: BSD-2-Clause
"""2-D transform in the Amaranth simulator: bit-exact against the model,
latency and block period as stated, gaps and back-pressure, aux reads."""

import numpy as np
import pytest

from rtl.fft.fft2d import FFT2D


def block_items(re, im, inverse):
    h, w = re.shape
    return [{"re": int(re[k // w, k % w]), "im": int(im[k // w, k % w]), "inverse": int(inverse),
             "first": int(k == 0), "last": int(k == w * h - 1)} for k in range(w * h)]


def simulate(sim, dut, blocks, **kw):
    items = [it for re, im, inv in blocks for it in block_items(re, im, inv)]
    return sim(dut, items, **kw)


def check(dut, blocks, out):
    h, w = dut.shape
    n = w * h
    for b, (re, im, inv) in enumerate(blocks):
        x, y, _ = dut.model(re, im, inverse=inv)
        chunk = out[b * n:(b + 1) * n]
        np.testing.assert_array_equal(np.array([o[0] for o in chunk]).reshape(h, w), x)
        np.testing.assert_array_equal(np.array([o[1] for o in chunk]).reshape(h, w), y)
        assert [o[2] for o in chunk] == [int(k == 0) for k in range(n)]
        assert [o[3] for o in chunk] == [int(k == n - 1) for k in range(n)]
        assert all(o[4] == int(inv) for o in chunk)


def rand_blocks(rng, h, w, width, dirs):
    lim = 1 << (width - 3)
    return [(rng.integers(-lim, lim, (h, w)), rng.integers(-lim, lim, (h, w)), d) for d in dirs]


@pytest.mark.parametrize("shape", [(8, 8), (8, 16), (32, 8), (32, 32)])
def test_back_to_back_latency_and_period(shape, rng, stream_sim):
    h, w = shape
    dut = FFT2D(w, h, width=20, twiddle_width=14)
    blocks = rand_blocks(rng, h, w, 20, [False, True])
    out, t_in, t_out = simulate(stream_sim, dut, blocks)
    check(dut, blocks, out)
    n = w * h
    assert t_out[0] - t_in[0] == dut.latency
    assert t_in[n] - t_in[0] == dut.block_period
    assert t_in[:n] == list(range(t_in[0], t_in[0] + n))     # 1 sample/clock in
    assert t_out[:n] == list(range(t_out[0], t_out[0] + n))  # 1 sample/clock out


@pytest.mark.parametrize("shape", [(8, 8), (16, 8)])
def test_gaps_and_backpressure(shape, rng, stream_sim):
    h, w = shape
    dut = FFT2D(w, h, width=18, twiddle_width=12, rounding="convergent")
    blocks = rand_blocks(rng, h, w, 18, [True, False, False])
    out, _, _ = simulate(stream_sim, dut, blocks, rng=rng, idle=0.3, stall=0.4)
    check(dut, blocks, out)


def test_aux_read_port_sees_result(rng, stream_sim):
    dut = FFT2D(8, 8, width=16, twiddle_width=12)
    blocks = rand_blocks(rng, 8, 8, 16, [False])
    seen = {}

    async def after(ctx):
        for _ in range(5):
            await ctx.tick()
        assert not ctx.get(dut.busy)
        for addr in (0, 9, 63):
            ctx.set(dut.aux_addr, addr)
            ctx.set(dut.aux_en, 1)
            await ctx.tick()
            ctx.set(dut.aux_en, 0)
            seen[addr] = ctx.get(dut.aux_data)
    out, _, _ = simulate(stream_sim, dut, blocks, after=after)
    check(dut, blocks, out)
    x, y, _ = dut.model(*blocks[0][:2])
    for addr, word in seen.items():
        re = word & 0xFFFF
        im = (word >> 16) & 0xFFFF
        re -= (re & 0x8000) << 1
        im -= (im & 0x8000) << 1
        assert (re, im) == (x.flat[addr], y.flat[addr])


def test_bad_parameters():
    with pytest.raises(ValueError, match="w=48"):
        FFT2D(48, 64)
    with pytest.raises(ValueError, match="h=2048"):
        FFT2D(64, 2048)
