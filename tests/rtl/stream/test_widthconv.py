# SPDX-License-Identifier: BSD-2-Clause
"""The 4 -> 1 width converter of the big-window capture in the Amaranth simulator."""

import random

import pytest
from amaranth.sim import Simulator

from rtl.stream.widthconv import PixelSerializer

W, H = 8, 16


def ref_pixels(entries, w=W):
    """What the converter must emit for ``entries``: (pixels, aborts, pending)."""
    out, aborts, pend = [], 0, None
    for e in entries:
        if pend is not None:
            out[pend] = out[pend][:5] + (e["end_prev"],)
            pend = None
        aborts += e["abort_prev"]
        lanes = [p for p in range(4) if e["mask"] >> p & 1]
        for k, p in enumerate(lanes):
            out.append((e["grey"][p], (e["col"] + p) % (2 * w), e["row"], (e["win"] >> p) & 1,
                        int(e["first"] and k == 0), int(e["final"] and k == len(lanes) - 1)))
        if lanes and e["maybe"]:
            pend = len(out) - 1
    if pend is not None:
        out = out[:pend]  # still held back: nothing tells yet whether it is the last
    return out, aborts, pend is not None


def random_entry(prng, marker_rate=0.1):
    if prng.random() < marker_rate:
        mask = 0
    else:
        mask = prng.randrange(1, 16)
    flags = prng.choice(["none", "none", "first", "final", "maybe", "maybe"])
    return {
        "grey": [prng.randrange(256) for _ in range(4)],
        "mask": mask, "win": prng.randrange(16) & mask,
        "col": prng.randrange(2 * W), "row": prng.randrange(2 * H),
        "first": int(flags == "first"), "final": int(flags == "final"),
        "maybe": int(flags == "maybe"),
        "end_prev": int(prng.random() < 0.5), "abort_prev": int(prng.random() < 0.1),
    }


def run(entries, prng=None, idle=0.0, stall=0.0, max_cycles=20000):
    dut = PixelSerializer(W, H)
    got, stamps, pulses = [], [], {"done": 0, "abort": 0}
    state = {"cycle": 0, "fed": 0}

    async def src(ctx):
        for e in entries:
            while prng is not None and prng.random() < idle:
                ctx.set(dut.i.valid, 0)
                await ctx.tick()
            ctx.set(dut.i.valid, 1)
            ctx.set(dut.i.payload, e)
            await ctx.tick().until(dut.i.ready)
            state["fed"] += 1
        ctx.set(dut.i.valid, 0)

    async def snk(ctx):
        quiet = 0
        while quiet < 40:
            assert state["cycle"] < max_cycles, f"stuck after {len(got)} pixels"
            rdy = not (prng is not None and prng.random() < stall)
            ctx.set(dut.o.ready, int(rdy))
            _, _, v, p, d, a = await ctx.tick().sample(dut.o.valid, dut.o.payload, dut.done, dut.abort)
            state["cycle"] += 1
            pulses["done"] += d
            pulses["abort"] += a
            if v and rdy:
                got.append((p.grey, p.col, p.row, p.in_win, p.first, p.last))
                stamps.append(state["cycle"])
            quiet = quiet + 1 if state["fed"] == len(entries) and not v else 0

    sim = Simulator(dut)
    sim.add_clock(1e-8)
    sim.add_testbench(src)
    sim.add_testbench(snk)
    sim.run()
    return [tuple(int(x) for x in g) for g in got], stamps, pulses


@pytest.mark.parametrize("idle,stall", [(0.0, 0.0), (0.4, 0.0), (0.0, 0.5), (0.3, 0.3)])
def test_random_entries_order_and_content(idle, stall, rng):
    prng = random.Random(int(rng.integers(2 ** 32)))
    entries = [random_entry(prng) for _ in range(150)]
    got, _, pulses = run(entries, prng, idle, stall)
    want, aborts, _ = ref_pixels(entries)
    assert got == want
    assert pulses["abort"] == aborts
    assert pulses["done"] == sum(p[5] for p in want)


def test_one_pixel_per_clock_when_fed_continuously(rng):
    prng = random.Random(int(rng.integers(2 ** 32)))
    entries = []
    for k in range(60):
        e = random_entry(prng, marker_rate=0.0)
        e.update(maybe=0, abort_prev=0, end_prev=0, final=0, first=int(k == 0))
        entries.append(e)
    entries[-1]["final"] = 1
    # single-lane entries are the hard case: one entry a clock
    for e in entries[10:20]:
        e["mask"] = 1 << prng.randrange(4)
    got, stamps, _ = run(entries)
    want, _, _ = ref_pixels(entries)
    assert got == want
    assert stamps == list(range(stamps[0], stamps[0] + len(stamps))), "a bubble in the output"
    assert stamps[0] == PixelSerializer(W, H).latency + 1


def test_maybe_pixel_held_until_resolved():
    base = {"grey": [1, 2, 3, 4], "win": 0, "col": 3, "row": 5, "first": 0, "final": 0,
            "maybe": 0, "end_prev": 0, "abort_prev": 0}
    a = dict(base, mask=0b0110, first=1, maybe=1)
    got, _, _ = run([a])
    assert [g[0] for g in got] == [2], "the possibly-last pixel must wait"
    end = dict(base, mask=0, end_prev=1)
    got, _, pulses = run([a, end])
    assert [(g[0], g[4], g[5]) for g in got] == [(2, 1, 0), (3, 0, 1)]
    assert pulses["done"] == 1
    nxt = dict(base, mask=0b1000)
    got, _, _ = run([a, nxt])
    assert [(g[0], g[5]) for g in got] == [(2, 0), (3, 0), (4, 0)]
    ab = dict(base, mask=0, abort_prev=1)
    got, _, pulses = run([a, ab])
    assert [(g[0], g[5]) for g in got] == [(2, 0), (3, 0)]
    assert pulses == {"done": 0, "abort": 1}


def test_columns_wrap_modulo_big_width():
    e = {"grey": [9, 8, 7, 6], "mask": 0b0011, "win": 0b0010, "col": 2 * W - 1, "row": 0,
         "first": 1, "final": 1, "maybe": 0, "end_prev": 0, "abort_prev": 0}
    got, _, _ = run([e])
    assert got == [(9, 2 * W - 1, 0, 0, 1, 0), (8, 0, 0, 1, 0, 1)]


@pytest.mark.parametrize("kw", [dict(win_w=4), dict(win_h=48), dict(lanes=3)])
def test_bad_parameters(kw):
    with pytest.raises(ValueError, match=list(kw)[0]):
        PixelSerializer(**{"win_w": 8, "win_h": 8, **kw})
