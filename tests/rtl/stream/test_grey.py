# SPDX-License-Identifier: BSD-2-Clause
"""Grey conversion of 4 lanes in the Amaranth simulator, bit-exact to grey_model,
for 8-bit and 10-bit grey."""

import numpy as np
import pytest
from amaranth.sim import Simulator

from rtl.stream.box_model import frame_to_beats
from rtl.stream.grey import GreyLanes
from rtl.stream.grey_model import grey_model


def run(words, weights, ens, grey_bits=8, lanes=4):
    """Feed one ``24 * lanes``-bit word a clock with enable pattern ``ens``;
    returns the grey words seen after each enabled clock, aligned to
    ``latency``."""
    dut = GreyLanes(lanes, grey_bits)
    outs = []

    async def bench(ctx):
        k = 0
        fed = []
        for en in ens:
            if k < len(words):
                ctx.set(dut.rgb, words[k])
                ctx.set(dut.wr, weights[k][0])
                ctx.set(dut.wg, weights[k][1])
                ctx.set(dut.wb, weights[k][2])
            ctx.set(dut.en, en)
            await ctx.tick()
            if en:
                fed.append(k)
                outs.append(ctx.get(dut.grey))
                k += 1
        return fed

    sim = Simulator(dut)
    sim.add_clock(1e-8)
    sim.add_testbench(bench)
    sim.run()
    return outs


@pytest.mark.parametrize("grey_bits", [8, 10])
def test_random_pixels_and_weights_with_enable_gaps(grey_bits, rng):
    n = 300
    rgb = rng.integers(0, 256, (n, 4, 3), dtype=np.uint8)
    rgb[:8] = 255                                       # saturation with any weight sum > 256
    rgb[8:12] = 0
    weights = [tuple(int(v) for v in rng.integers(0, 256, 3)) for _ in range(n)]
    weights[:4] = [(255, 255, 255), (77, 150, 29), (0, 0, 0), (86, 85, 86)]
    words = [frame_to_beats(rgb[k][None])[0][0] for k in range(n)]
    ens = [int(v) for v in rng.random(2 * n + 10) < 0.6] + [1] * (n + 4)
    outs = run(words, weights, ens, grey_bits)
    lat = GreyLanes().latency
    mask = (1 << grey_bits) - 1
    for k in range(n):
        want = grey_model(rgb[k], weights[k], grey_bits)
        got = [(outs[k + lat - 1] >> (grey_bits * p)) & mask for p in range(4)]
        assert got == [int(v) for v in want], f"word {k}: weights {weights[k]} rgb {rgb[k].tolist()}"
    assert sum(sum(w) > 256 for w in weights) > n // 2, "the sample must exercise saturation"
    # both ends of the range and, at 10 bits, values no 8-bit grey can take
    seen = {int(v) for k in range(n) for v in grey_model(rgb[k], weights[k], grey_bits)}
    assert {0, mask} <= seen
    if grey_bits > 8:
        assert any(v % 4 for v in seen)


@pytest.mark.parametrize("lanes", [1, 3, 5])
def test_odd_lane_counts(lanes, rng):
    """Lanes share a multiplier in pairs; an odd count leaves the last one
    its own, and every lane is still bit-exact."""
    n = 60
    rgb = rng.integers(0, 256, (n, lanes, 3), dtype=np.uint8)
    rgb[:2] = 255
    weights = [tuple(int(v) for v in rng.integers(0, 256, 3)) for _ in range(n)]
    # UG934: G in [7:0], B in [15:8], R in [23:16] of each pixel
    words = [sum((int(g) | int(b) << 8 | int(r) << 16) << (24 * p)
                 for p, (r, g, b) in enumerate(rgb[k])) for k in range(n)]
    outs = run(words, weights, [1] * (n + 4), 10, lanes)
    lat = GreyLanes().latency
    for k in range(n):
        got = [(outs[k + lat - 1] >> (10 * p)) & 1023 for p in range(lanes)]
        assert got == [int(v) for v in grey_model(rgb[k], weights[k], 10)], f"word {k}"


def test_weights_are_sampled_with_the_pixel():
    """Changing the weights after a pixel entered must not alter its grey."""
    rgb = np.array([[[200, 100, 50]] * 4], dtype=np.uint8)
    word = frame_to_beats(rgb)[0][0]
    outs = run([word, word, word], [(77, 150, 29), (0, 0, 0), (255, 255, 255)], [1, 1, 1, 1, 1])
    want = [int(grey_model(rgb[0, :1], w)[0]) for w in [(77, 150, 29), (0, 0, 0), (255, 255, 255)]]
    assert [outs[k + 1] & 0xFF for k in range(3)] == want


@pytest.mark.parametrize("lanes", [0, 9, "4"])
def test_bad_lanes(lanes):
    with pytest.raises(ValueError, match="lanes"):
        GreyLanes(lanes)


@pytest.mark.parametrize("bits", [9, 12])
def test_bad_grey_bits(bits):
    with pytest.raises(ValueError, match=f"grey_bits={bits}"):
        GreyLanes(4, bits)


def test_grey_width():
    assert len(GreyLanes(4).grey) == 32 and len(GreyLanes(4, 10).grey) == 40
