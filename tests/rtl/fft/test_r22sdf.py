# SPDX-License-Identifier: BSD-2-Clause
"""R2^2SDF core in the Amaranth simulator, bit-exact against the model."""

import numpy as np
import pytest

from rtl.fft.model import bitrev
from rtl.fft.r22sdf import R22SDF


def items_for(re, im, inverse=False):
    n = re.shape[1]
    return [{"re": int(re[t, k]), "im": int(im[t, k]), "inverse": int(inverse),
             "first": int(k == 0), "last": int(k == n - 1)}
            for t in range(re.shape[0]) for k in range(n)]


def check(dut, re, im, out, inverse=False):
    n = dut.n
    x, y, _ = dut.model(re, im, inverse=inverse)
    got_r = np.array([o[0] for o in out]).reshape(re.shape)
    got_i = np.array([o[1] for o in out]).reshape(re.shape)
    np.testing.assert_array_equal(got_r, x)
    np.testing.assert_array_equal(got_i, y)
    firsts = [o[2] for o in out]
    lasts = [o[3] for o in out]
    assert firsts == [int(k % n == 0) for k in range(len(out))]
    assert lasts == [int(k % n == n - 1) for k in range(len(out))]


@pytest.mark.parametrize("n", [8, 16, 32, 64])
@pytest.mark.parametrize("inverse", [False, True])
def test_random_with_gaps_and_backpressure(n, inverse, rng, stream_sim):
    dut = R22SDF(n, width=18, twiddle_width=14, rounding="half_up")
    t = 3
    re = rng.integers(-2**17, 2**17, (t, n))
    im = rng.integers(-2**17, 2**17, (t, n))
    out, _, _ = stream_sim(dut, items_for(re, im, inverse), rng=rng, idle=0.3, stall=0.3)
    check(dut, re, im, out, inverse)
    assert all(o[4] == int(inverse) for o in out)


@pytest.mark.parametrize("rounding", ["trunc", "convergent"])
def test_rounding_modes_and_schedule(rounding, rng, stream_sim):
    n = 16
    dut = R22SDF(n, width=20, twiddle_width=12, rounding=rounding, scaling=(1, 0, 1, 0))
    re = rng.integers(-2**16, 2**16, (3, n))
    im = rng.integers(-2**16, 2**16, (3, n))
    out, _, _ = stream_sim(dut, items_for(re, im), rng=rng, idle=0.1, stall=0.1)
    check(dut, re, im, out)


def test_special_inputs_and_latency(stream_sim):
    """Impulse, DC, full scale, alternating sign, maximum magnitude,
    back to back with no gaps: output i leaves exactly latency clocks after
    input i once the stream runs."""
    n, w = 64, 32
    dut = R22SDF(n, width=w, twiddle_width=18)
    m = (1 << (w - 1)) - 1
    rows = [
        [m] + [0] * (n - 1),
        [-m - 1] * n,
        [m if k % 2 == 0 else -m - 1 for k in range(n)],
        [(-1) ** (k // 3) * m for k in range(n)],
    ]
    re = np.array(rows, dtype=np.int64)
    im = np.array([r[::-1] for r in rows], dtype=np.int64)
    out, t_in, t_out = stream_sim(dut, items_for(re, im))
    check(dut, re, im, out)
    # back to back, no gaps: 1 sample per clock in, and the first output
    # exactly `latency` clocks after the first input
    assert t_in == list(range(t_in[0], t_in[0] + len(t_in)))
    assert t_out[0] - t_in[0] == dut.latency
    assert t_out[:n * 3] == list(range(t_out[0], t_out[0] + n * 3))
    assert dut.latency == 63 + 6 + 2 * 3


def test_overflow_sticky_and_clear(stream_sim):
    n, w = 16, 16
    dut = R22SDF(n, width=w, twiddle_width=16, scaling=(1,) * 4, rounding="trunc")
    m = (1 << (w - 1)) - 1
    re = np.zeros((1, n), dtype=np.int64)
    im = np.zeros((1, n), dtype=np.int64)
    for idx, (a, b) in {1: (m, m), 9: (-m - 1, -m - 1), 5: (-m - 1, m), 13: (m, -m - 1)}.items():
        re[0, idx], im[0, idx] = a, b
    _, _, over = dut.model(re, im)
    assert over
    flags = []

    async def watch(ctx):
        for _ in range(300):
            await ctx.tick()
        flags.append(ctx.get(dut.overflow))
        ctx.set(dut.clear, 1)
        await ctx.tick()
        ctx.set(dut.clear, 0)
        await ctx.tick()
        flags.append(ctx.get(dut.overflow))

    out, _, _ = stream_sim(dut, items_for(re, im), extra=[watch])
    check(dut, re, im, out)
    assert flags == [1, 0]


def test_framing_error_flagged(rng, stream_sim):
    n = 8
    dut = R22SDF(n, width=16, twiddle_width=12)
    re = rng.integers(-100, 100, (2, n))
    items = items_for(re, re)
    items[3]["first"] = 1  # a start of transform in the middle
    flag = []

    async def watch(ctx):
        for _ in range(200):
            await ctx.tick()
        flag.append(ctx.get(dut.framing_error))

    out, _, _ = stream_sim(dut, items, extra=[watch])
    assert flag == [1]
    check(dut, re, re, out)  # the data path does not care


def test_output_is_bit_reversed_order(stream_sim):
    n = 16
    dut = R22SDF(n, width=16, twiddle_width=14)
    re = np.zeros((1, n), dtype=np.int64)
    re[0, 1] = 16 * 100  # single tone: bin k = exp(-2 pi j k / 16) * 100
    out, _, _ = stream_sim(dut, items_for(re, np.zeros_like(re)))
    nat = np.array([complex(o[0], o[1]) for o in out])[bitrev(n)]
    ref = np.fft.fft(re[0]) / n
    assert np.abs(nat - ref).max() < 2


@pytest.mark.parametrize("kw,match", [(dict(n=4), "n=4"), (dict(n=2048), "n=2048"),
                                      (dict(n=48), "n=48"), (dict(width=40), "width=40"),
                                      (dict(scaling=(1, 1)), "scaling"),
                                      (dict(rounding="up"), "rounding='up'")])
def test_bad_parameters(kw, match):
    with pytest.raises(ValueError, match=match):
        R22SDF(**kw)


@pytest.mark.parametrize("hold", [0, 1])
def test_hold_waits_for_the_next_transform(hold, rng):
    """Two transforms with a long gap between them: with ``hold`` low the
    core flushes the first with phantom transforms (``i.ready`` low for
    ``n`` clocks of the gap or more); with it high the core waits, ``i.ready`` stays
    high and the second transform pushes the first out. Both bit-exact."""
    from amaranth.sim import Simulator
    n, gap = 16, 80
    dut = R22SDF(n, width=18, twiddle_width=14)
    re = rng.integers(-2**17, 2**17, (2, n))
    im = rng.integers(-2**17, 2**17, (2, n))
    items = items_for(re, im)
    log = {"out": [], "not_ready": 0, "out_in_gap": 0}

    async def bench(ctx):
        ctx.set(dut.o.ready, 1)
        ctx.set(dut.hold, hold)
        seq = items[:n] + [None] * gap + items[n:]
        k = 0
        while k < len(seq) or len(log["out"]) < 2 * n:
            it = seq[k] if k < len(seq) else None
            # the stream ends: nothing more follows, the core flushes
            ctx.set(dut.hold, hold and k < len(seq))
            ctx.set(dut.i.valid, it is not None)
            if it is not None:
                ctx.set(dut.i.payload, it)
            if ctx.get(dut.o.valid):
                p = ctx.get(dut.o.payload)
                log["out"].append((p.re, p.im, p.first, p.last, p.inverse))
                log["out_in_gap"] += n <= k < n + gap
            if n <= k < n + gap:
                log["not_ready"] += not ctx.get(dut.i.ready)
            if it is None or ctx.get(dut.i.ready):
                k += 1
            await ctx.tick()
            log["clocks"] = log.get("clocks", 0) + 1
            assert log["clocks"] < 10 * len(seq), "stuck"

    sim = Simulator(dut)
    sim.add_clock(1e-8)
    sim.add_testbench(bench)
    sim.run()
    check(dut, re, im, log["out"])
    if hold:
        assert log["not_ready"] == 0 and log["out_in_gap"] < n
    else:
        # whole phantom transforms until the last output has left
        assert log["not_ready"] >= n and log["out_in_gap"] == n
