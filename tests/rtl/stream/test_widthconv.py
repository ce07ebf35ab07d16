# SPDX-License-Identifier: BSD-2-Clause
"""The 4 -> 1 width converter of the big-window capture in the Amaranth simulator,
with pixels and with the cell sums of the sampling steps (wider lanes, the
line information passed along)."""

import random

import pytest
from amaranth.sim import Simulator

from rtl.stream.widthconv import PixelSerializer, lane_widths, pack_lanes
from tests.rtl.conftest import stream_source

W, H = 8, 16
#: The line information of an entry at k = 0.
LINE0 = {"k": 0, "sub_first": 1, "emit": 1}


def ref_pixels(entries, w=W):
    """What the converter must emit for ``entries``: (pixels, aborts, pending)."""
    out, aborts, pend = [], 0, None
    for e in entries:
        if pend is not None:
            out[pend] = out[pend][:5] + (e["end_prev"],) + out[pend][6:]
            pend = None
        aborts += e["abort_prev"]
        lanes = [p for p in range(4) if e["mask"] >> p & 1]
        line = tuple(e["line"][f] for f in ("k", "sub_first", "emit"))
        for k, p in enumerate(lanes):
            out.append((e["grey"][p], (e["col"] + p) % (2 * w), e["row"], (e["win"] >> p) & 1,
                        int(e["first"] and k == 0), int(e["final"] and k == len(lanes) - 1),
                        line))
        if lanes and e["maybe"]:
            pend = len(out) - 1
    if pend is not None:
        out = out[:pend]  # still held back: nothing tells yet whether it is the last
    return out, aborts, pend is not None


def random_entry(prng, marker_rate=0.1, decim_max=0):
    if prng.random() < marker_rate:
        mask = 0
    else:
        mask = prng.randrange(1, 16)
    flags = prng.choice(["none", "none", "first", "final", "maybe", "maybe"])
    return {
        "grey": [prng.randrange(1 << wd) for wd in lane_widths(4, 8, decim_max)],
        "line": {"k": prng.randrange(decim_max + 1), "sub_first": prng.randrange(2),
                 "emit": prng.randrange(2)},
        "mask": mask, "win": prng.randrange(16) & mask,
        "col": prng.randrange(2 * W), "row": prng.randrange(2 * H),
        "first": int(flags == "first"), "final": int(flags == "final"),
        "maybe": int(flags == "maybe"),
        "end_prev": int(prng.random() < 0.5), "abort_prev": int(prng.random() < 0.1),
    }


def run(entries, prng=None, idle=0.0, stall=0.0, max_cycles=20000, decim_max=0, trace=None):
    """Feed ``entries``; returns the pixels, their clocks and the pulse
    counts. With ``trace`` (a list), one ``(cycle, o.valid & o.ready,
    abort)`` per clock is appended to it."""
    dut = PixelSerializer(W, H, decim_max=decim_max)
    widths = lane_widths(4, 8, decim_max)
    got, stamps, pulses = [], [], {"done": 0, "abort": 0}
    state = {"cycle": 0, "fed": 0}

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
                got.append((p.grey, p.col, p.row, p.in_win, p.first, p.last,
                            (p.line.k, p.line.sub_first, p.line.emit)))
                stamps.append(state["cycle"])
            if trace is not None:
                trace.append((state["cycle"], int(v and rdy), a))
            quiet = quiet + 1 if state["fed"] == len(entries) and not v else 0

    sim = Simulator(dut)
    sim.add_clock(1e-8)
    sim.add_testbench(stream_source(
        dut.i, [dict(e, grey=pack_lanes(e["grey"], widths)) for e in entries], rng=prng,
        idle=idle, taken=lambda: state.update(fed=state["fed"] + 1)))
    sim.add_testbench(snk)
    sim.run()
    return [tuple(int(x) for x in g[:6]) + (tuple(int(x) for x in g[6]),) for g in got], \
        stamps, pulses


@pytest.mark.parametrize("idle,stall,decim_max", [(0.0, 0.0, 0), (0.4, 0.0, 0), (0.0, 0.5, 0),
                                                  (0.3, 0.3, 0), (0.3, 0.3, 4)])
def test_random_entries_order_and_content(idle, stall, decim_max, rng):
    prng = random.Random(int(rng.integers(2 ** 32)))
    entries = [random_entry(prng, decim_max=decim_max) for _ in range(150)]
    got, _, pulses = run(entries, prng, idle, stall, decim_max=decim_max)
    want, aborts, _ = ref_pixels(entries)
    if decim_max:
        assert max(g[0] for g in got) > 1 << 11, "lane 0 is grey_bits + decim_max wide"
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
            "maybe": 0, "end_prev": 0, "abort_prev": 0, "line": LINE0}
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


@pytest.mark.parametrize("stall", [0.0, 0.6])
def test_abort_pulses_between_the_captures(stall, rng):
    """``abort`` comes after every pixel before the marker has been taken and
    before any pixel after it is offered, even when ``o`` is stalled."""
    prng = random.Random(int(rng.integers(2 ** 32)))
    base = {"grey": [1, 2, 3, 4], "win": 0, "col": 0, "row": 0, "first": 0, "final": 0,
            "maybe": 0, "end_prev": 0, "abort_prev": 0, "line": LINE0}
    entries = []
    for n in range(6):
        entries += [dict(base, mask=0b1111, first=1, grey=[10 * n + p for p in range(4)]),
                    dict(base, mask=0b0011, maybe=1, grey=[10 * n + 5, 10 * n + 6, 0, 0]),
                    # the marker may carry the next capture's first lanes
                    dict(base, mask=0b0100 if n % 2 else 0, abort_prev=1, first=n % 2,
                         grey=[0, 0, 10 * n + 9, 0])]
    trace = []
    got, _, pulses = run(entries, prng, stall=stall, trace=trace)
    want, aborts, _ = ref_pixels(entries)
    assert got == want and pulses["abort"] == aborts == 6
    # pixels (by grey) taken before each pulse: exactly those before its marker
    before, seen = [], 0
    order = [g[0] for g in got]
    for _, took, ab in trace:
        seen += took
        if ab:
            before.append(seen)
    per_marker = [order.index(10 * n + 6) + 1 for n in range(6)]
    assert before == per_marker, (before, per_marker)


def test_lane_widths():
    """Each lane as wide as its largest sum: lane j holds cells of 2**k
    lanes for j < 4 >> k, lane 0 the cells wider than a beat too."""
    assert lane_widths(4, 8, 0) == [8] * 4
    assert lane_widths(4, 8, 1) == [9, 9, 8, 8]
    assert lane_widths(4, 10, 4) == [14, 11, 10, 10]
    assert pack_lanes([1, 2, 3, 4], [12, 9, 8, 8]) == 1 | 2 << 12 | 3 << 21 | 4 << 29
    with pytest.raises(ValueError, match="fit"):
        pack_lanes([512, 0, 0, 0], [9, 9, 8, 8])


def test_columns_wrap_modulo_big_width():
    e = {"grey": [9, 8, 7, 6], "mask": 0b0011, "win": 0b0010, "col": 2 * W - 1, "row": 0,
         "first": 1, "final": 1, "maybe": 0, "end_prev": 0, "abort_prev": 0, "line": LINE0}
    got, _, _ = run([e])
    assert [g[:6] for g in got] == [(9, 2 * W - 1, 0, 0, 1, 0), (8, 0, 0, 1, 0, 1)]


@pytest.mark.parametrize("kw", [dict(win_w=4), dict(win_h=48), dict(lanes=3), dict(decim_max=7),
                                dict(decim_max=-1)])
def test_bad_parameters(kw):
    with pytest.raises(ValueError, match=list(kw)[0]):
        PixelSerializer(**{"win_w": 8, "win_h": 8, **kw})
