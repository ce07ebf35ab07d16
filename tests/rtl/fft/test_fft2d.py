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


def _bitrev(v, bits):
    return int(format(v, f"0{bits}b")[::-1], 2) if bits else v


def _run_cols(dut, blocks, cols, rng, idle=0.0, stall=0.0):
    """Blocks through ``dut`` with ``cols_out`` set per block (taken with its
    first sample); returns ``(outputs, clocks of the outputs, clocks of the
    inputs, framing_error)``."""
    from amaranth.sim import Simulator
    items = [(it, c) for (re, im, inv), c in zip(blocks, cols) for it in block_items(re, im, inv)]
    out, t_out, t_in, cyc, flags = [], [], [], [0], {}

    async def clock(ctx):
        while True:
            await ctx.tick()
            cyc[0] += 1

    async def src(ctx):
        for it, c in items:
            while idle and rng.random() < idle:
                ctx.set(dut.i.valid, 0)
                await ctx.tick()
            ctx.set(dut.i.valid, 1)
            ctx.set(dut.i.payload, it)
            ctx.set(dut.cols_out, c)
            await ctx.tick().until(dut.i.ready)
            t_in.append(cyc[0] - 1)
        ctx.set(dut.i.valid, 0)

    async def snk(ctx):
        while len(out) < len(items) and cyc[0] < 100 * len(items):
            rdy = not (stall and rng.random() < stall)
            ctx.set(dut.o.ready, int(rdy))
            _, _, v, p = await ctx.tick().sample(dut.o.valid, dut.o.payload)
            if v and rdy:
                out.append((p.re, p.im, p.first, p.last, p.inverse))
                t_out.append(cyc[0] - 1)
        flags["framing"] = ctx.get(dut.framing_error)

    sim = Simulator(dut)
    sim.add_clock(1e-8)
    sim.add_process(clock)
    sim.add_testbench(src)
    sim.add_testbench(snk)
    sim.run()
    return out, t_out, t_in, flags["framing"]


@pytest.mark.parametrize("shape", [(8, 8), (16, 8)])
def test_column_order_output(shape, rng):
    """``cols_out`` blocks leave from the COLS pass in column order (rows
    bit-reversed), bit-exact, and before a raster block's first output
    would; raster blocks around them are unchanged."""
    h, w = shape
    n, lh = w * h, (h - 1).bit_length()
    dut = FFT2D(w, h, width=18, twiddle_width=12)
    blocks = rand_blocks(rng, h, w, 18, [False, True, False, True])
    cols = [0, 1, 0, 1]
    out, t_out, t_in, framing = _run_cols(dut, blocks, cols, rng, idle=0.2)
    assert not framing
    for b, ((re, im, inv), c) in enumerate(zip(blocks, cols)):
        x, y, _ = dut.model(re, im, inverse=inv)
        chunk = out[b * n:(b + 1) * n]
        if c:
            rows = [_bitrev(k % h, lh) for k in range(n)]
            x, y = x[rows, [k // h for k in range(n)]], y[rows, [k // h for k in range(n)]]
        np.testing.assert_array_equal([o[0] for o in chunk], x.reshape(-1))
        np.testing.assert_array_equal([o[1] for o in chunk], y.reshape(-1))
        assert [o[2] for o in chunk] == [int(k == 0) for k in range(n)]
        assert [o[3] for o in chunk] == [int(k == n - 1) for k in range(n)]
        assert all(o[4] == int(inv) for o in chunk)
    # an isolated block: the last column-order result comes before the
    # first raster one would
    one = blocks[:1]
    _, t_cols, t_in_c, _ = _run_cols(FFT2D(w, h, width=18, twiddle_width=12), one, [1], rng)
    assert t_cols[-1] - t_in_c[0] < dut.latency
    assert t_cols[1:] != [] and t_cols[-1] - t_cols[0] >= n - 1


def test_column_order_needs_a_ready_consumer(rng):
    """The column core cannot wait: a result the consumer refuses is
    flagged (framing_error), never silently lost."""
    dut = FFT2D(8, 8, width=16, twiddle_width=12)
    blocks = rand_blocks(rng, 8, 8, 16, [True])
    out, _, _, framing = _run_cols(dut, blocks, [1], rng, stall=0.3)
    assert framing and len(out) < 64
