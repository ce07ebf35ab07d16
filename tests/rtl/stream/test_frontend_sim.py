# SPDX-License-Identifier: BSD-2-Clause
"""The whole video front end in the Amaranth simulator against the beat-level
reference: random good and bad streams, latency, throughput, back-pressure,
and the late latching of the position and capture request."""

import random
from collections import Counter

import numpy as np
import pytest
from amaranth.sim import Simulator

from rtl.spec.params import FixedParams
from rtl.spec.regmap import DECIM_WIDTH
from rtl.stream.box_model import big_window_pixels
from rtl.stream.frontend import ERROR_PORTS, VideoFrontEnd
from rtl.stream.frontend_model import (CONTROL_FIELDS, ERROR_NAMES, LINE_FIELDS, FrontEndModel,
                                       default_controls, flatten_lines, frame_lines, window_top)
from rtl.stream.grey_model import grey_model

CTL_BITS = dict(grey_wr=8, grey_wg=8, grey_wb=8, pos_x=13, pos_y=12, pos_k=3, capture=1,
                box_en=1, box_x=13, box_y=12, box_w=12, box_h=12, box_thick=2, box_colour=24)
#: Controls latched at the start of frame only: the harness may put garbage
#: on them at any other time.
SOF_BITS = {k: b for k, b in CTL_BITS.items() if k not in LINE_FIELDS}


def random_controls(prng, fw, fh, w, h, ks=(0,)):
    """Random controls; ``pos_k`` from ``ks`` (values above ``decim_max``
    included, to be clamped), the window at any place around the frame
    at that step."""
    k = ks[0] if len(ks) == 1 else prng.choice(ks)   # (the k = 0 streams as they were)
    s = 1 << min(k, 4)
    return default_controls(
        grey_wr=prng.randrange(256), grey_wg=prng.randrange(256), grey_wb=prng.randrange(256),
        pos_x=prng.choice([prng.randrange(fw + 2 * w * s), prng.randrange(4),
                           fw - 1 - prng.randrange(4), 8191]),
        pos_y=prng.choice([prng.randrange(fh + 2 * h * s), 0, fh - 1, 4095]), pos_k=k,
        capture=int(prng.random() < 0.85), box_en=int(prng.random() < 0.7),
        box_x=prng.randrange(fw + 8), box_y=prng.randrange(fh + 8), box_w=prng.randrange(2 * fw),
        box_h=prng.randrange(2 * fh), box_thick=prng.randrange(4), box_colour=prng.randrange(1 << 24))


def garbage_controls(prng):
    """Random values of the controls latched at the start of frame only."""
    return {k: prng.randrange(1 << b) for k, b in SOF_BITS.items()}


def random_moves(fw, fh, w, h, ks=(0,), decim_max=4):
    """A generator of new ``pos_x``, ``pos_y``, ``pos_k``, ``capture``
    values, as the tracker core changes them at any time; half of them put
    the big window's top row inside the frame, below line 0, where the
    decision waits for it."""
    def move(prng):
        c = random_controls(prng, fw, fh, w, h, ks)
        if prng.random() < 0.5:
            c["pos_y"] = (h << min(c["pos_k"], decim_max)) + prng.randrange(fh)
        return {k: c[k] for k in LINE_FIELDS}
    return move


def simulate(dut, beats, ctls, prng, *, idle=0.0, stall=0.0, big_stall=0.0, clear_at=None,
             moves=None, churn=0.0, mover=None, max_cycles=400000):
    """Drive ``beats`` (word, tuser, tlast) into the front end.

    The controls for the k-th ``tuser`` beat are ``ctls[k]`` while that beat
    is offered; the start-of-frame-only ones are garbage at other times (they
    must be latched, not sampled). ``pos_x``, ``pos_y``, ``capture`` keep
    their values, except that ``moves[i]`` (a dict of them) is applied when
    beat ``i`` is offered, and with probability ``churn`` at each offered
    beat or idle clock ``mover(prng)`` gives new ones. Returns the output
    beats, the big pixels, pulse counts, status, the number of clocks
    ``s_axis_video_tready`` was low while the source offered a beat, and
    ``line_in``: per input beat, the ``pos_x``/``pos_y``/``capture`` values
    on the inputs while it was offered (what the reference must see)."""
    res = {"out": [], "big": [], "pulses": Counter(), "ready_low": 0, "status": {}, "t_in": [],
           "t_out": [], "t_big": [], "line_in": [], "done_at": [], "abort_at": []}
    st = {"done": False, "cycle": 0}
    moves = moves or {}
    cur = dict.fromkeys(LINE_FIELDS, 0)     # the inputs until the source first sets them

    def set_ctl(ctx, c):
        for k, v in c.items():
            ctx.set(getattr(dut, k), v)
            if k in cur:
                cur[k] = v

    async def src(ctx):
        k = 0
        for i, (wd, u, l) in enumerate(beats):
            while prng.random() < idle:
                ctx.set(dut.s_axis_video.tvalid, 0)
                if prng.random() < 0.2:
                    set_ctl(ctx, garbage_controls(prng))
                if prng.random() < churn:
                    set_ctl(ctx, mover(prng))
                await ctx.tick()
            if u:
                set_ctl(ctx, ctls[k])
                k += 1
            else:
                if prng.random() < 0.05:
                    set_ctl(ctx, garbage_controls(prng))
                if prng.random() < churn:
                    set_ctl(ctx, mover(prng))
                if i in moves:
                    set_ctl(ctx, moves[i])
            res["line_in"].append(dict(cur))
            ctx.set(dut.s_axis_video.tvalid, 1)
            ctx.set(dut.s_axis_video.tdata, wd)
            ctx.set(dut.s_axis_video.tuser, u)
            ctx.set(dut.s_axis_video.tlast, l)
            ctx.set(dut.clear_errors, int(clear_at == i))
            await ctx.tick().until(dut.s_axis_video.tready)
            ctx.set(dut.clear_errors, 0)
        ctx.set(dut.s_axis_video.tvalid, 0)
        st["done"] = True

    async def snk(ctx):
        quiet = 0
        while quiet < 8 * dut.fifo_depth + 40:
            assert st["cycle"] < max_cycles, f"no progress after {max_cycles} clocks"
            mr = int(prng.random() >= stall)
            br = int(prng.random() >= big_stall)
            ctx.set(dut.m_axis_video.tready, mr)
            ctx.set(dut.big.ready, br)
            (_, _, sv, sr, mv, md, mu, ml, bv, bp, sof, eof, bd, ba) = await ctx.tick().sample(
                dut.s_axis_video.tvalid, dut.s_axis_video.tready,
                dut.m_axis_video.tvalid, dut.m_axis_video.tdata, dut.m_axis_video.tuser,
                dut.m_axis_video.tlast, dut.big.valid, dut.big.payload,
                dut.sof, dut.eof, dut.big_done, dut.big_abort)
            st["cycle"] += 1
            if sv and not sr:
                res["ready_low"] += 1
            if sv and sr:
                res["t_in"].append(st["cycle"])
            if mv and mr:
                res["out"].append((md, mu, ml))
                res["t_out"].append(st["cycle"])
            # pulses and pixels sampled together: the pulses follow the
            # transfers of the clocks before
            if bd:
                res["done_at"].append(len(res["big"]))
            if ba:
                res["abort_at"].append(len(res["big"]))
            if bv and br:
                res["big"].append(tuple(int(x) for x in (bp.grey, bp.col, bp.row, bp.in_win,
                                                         bp.first, bp.last)))
                res["t_big"].append(st["cycle"])
            res["pulses"].update(sof=sof, eof=eof, done=bd, abort=ba)
            quiet = quiet + 1 if st["done"] and not mv and not bv else 0
        for name in ERROR_PORTS + ("frame_count", "frame_w", "frame_h", "in_sync"):
            res["status"][name] = ctx.get(getattr(dut, name))

    sim = Simulator(dut)
    sim.add_clock(1e-8)
    sim.add_testbench(src)
    sim.add_testbench(snk)
    sim.run()
    return res


def check_against_model(dut, beats, ctls, res, clear_at=None):
    model = FrontEndModel(dut.max_width, dut.max_height, dut.win_w, dut.win_h, dut.grey_bits,
                          dut.decim_max)
    want = []
    k = 0
    for i, (wd, u, l) in enumerate(beats):
        if clear_at == i:
            model.clear_errors()
        want.append((model.beat(wd, u, l, ctls[k] if u else res["line_in"][i]), u, l))
        k += u
    assert len(res["out"]) == len(want), "beats lost or duplicated"
    for i, (g, e) in enumerate(zip(res["out"], want)):
        assert g == e, f"output beat {i}: got {g[0]:024x}/{g[1]}/{g[2]}, want {e[0]:024x}/{e[1]}/{e[2]}"
    exp_big = [tuple(int(x) for x in p) for p in model.delivered()]
    assert res["big"] == exp_big, first_diff(res["big"], exp_big)
    st = res["status"]
    for name, port in zip(ERROR_NAMES, ERROR_PORTS):
        assert st[port] == model.errors[name], port
    assert (st["frame_count"], st["frame_w"], st["frame_h"], st["in_sync"]) == \
        (model.frame_count, model.frame_w, model.frame_h, int(model.in_sync))
    p = res["pulses"]
    assert (p["sof"], p["eof"], p["abort"]) == (model.sofs, model.eofs, model.aborts)
    assert p["done"] == sum(x[5] for x in exp_big)
    # each pulse right behind its capture's pixels, before the next capture's
    assert res["done_at"] == [i + 1 for i, x in enumerate(exp_big) if x[5]], "big_done timing"
    assert res["abort_at"] == model.abort_at, "big_abort out of order with the pixels"
    return model


def first_diff(a, b):
    for i, (x, y) in enumerate(zip(a, b)):
        if x != y:
            return f"big pixel {i}: got {x}, want {y} (of {len(a)} / {len(b)})"
    return f"lengths {len(a)} / {len(b)}"


def fuzz_stream(prng, w, h, max_wb, max_h, n_frames, sizes, ks=(0,)):
    """Frames of a few sizes, some of them broken in every way the front end
    must survive, each captured at a step from ``ks``; returns beats and the
    controls of every start of frame."""
    lines, ctls = [], []
    fw, fh = sizes[0]
    for _ in range(n_frames):
        if prng.random() < 0.15:
            fw, fh = prng.choice(sizes)
        frame = np.array([[[prng.randrange(256) for _ in range(3)] for _ in range(fw)]
                          for _ in range(fh)], dtype=np.uint8)
        fl = frame_lines(frame)
        kind = prng.choice(["good"] * 6 + ["early", "late", "long", "missing", "midline",
                                           "midstart", "nosof"])
        j = prng.randrange(1, fh) if fh > 1 else 0
        if kind == "early" and j and len(fl[j]) > 1:
            fl[j] = fl[j][:prng.randrange(1, len(fl[j]))]
        elif kind == "late" and j:
            fl[j] = fl[j] + [(prng.randrange(1 << 96), 0)] * prng.randrange(1, 4)
        elif kind == "long":
            fl[0] = fl[0] + [(prng.randrange(1 << 96), 0)] * (max_wb + 2 - len(fl[0]))
        elif kind == "missing":
            fl += [[(prng.randrange(1 << 96), 0)] * len(fl[0])] * prng.randrange(1, 3)
        elif kind == "midline" and len(fl[j]) > 1:
            b = prng.randrange(1, len(fl[j]))
            fl[j][b] = (fl[j][b][0], 1)
        elif kind == "midstart" and j:
            fl = fl[:j]
        elif kind == "nosof":
            fl[0][0] = (fl[0][0][0], 0)
        for line in fl:
            for _, u in line:
                if u:
                    ctls.append(random_controls(prng, fw, fh, w, h, ks))
        lines += fl
    lines.append([(0, 1), (0, 0)])   # a last start of frame completes a frame of unknown height
    ctls.append(default_controls())
    return flatten_lines(lines), ctls


@pytest.mark.parametrize("w,h,max_w,max_h,sizes,grey_bits", [
    (8, 8, 64, 24, [(32, 12), (64, 20), (24, 6), (4, 18)], 8),
    (8, 16, 96, 40, [(64, 24), (96, 8)], 8),
    (8, 8, 64, 24, [(32, 12), (64, 20), (24, 6), (4, 18)], 10),
])
def test_fuzz_against_reference(w, h, max_w, max_h, sizes, grey_bits, rng):
    prng = random.Random(int(rng.integers(2 ** 32)))
    dut = VideoFrontEnd(max_width=max_w, max_height=max_h, win_w=w, win_h=h, grey_bits=grey_bits)
    beats, ctls = fuzz_stream(prng, w, h, max_w // 4, max_h, 14, sizes)
    fw, fh = max(sizes)
    res = simulate(dut, beats, ctls, prng, idle=0.2, stall=0.25, big_stall=0.3, churn=0.03,
                   mover=random_moves(fw, fh, w, h))
    model = check_against_model(dut, beats, ctls, res)
    assert sum(model.errors.values()) > 0 and model.frame_count > 0 and len(res["big"]) > 0, \
        "the stream must exercise errors, complete frames and captures"
    # some captures were decided on a line after the start of frame
    assert any(c["line"] > 0 for c in model.captures), "no capture began below line 0"
    greys = {p[0] for p in res["big"]}
    assert max(greys) < 1 << grey_bits
    if grey_bits > 8:
        assert max(greys) > 255, "10-bit grey must use its top bits"
        assert len(dut.big.payload.grey) == 10


#: ``pos_k`` values of the step sweeps, drawn uniformly: 0 to ``decim_max`` = 4 (the
#: middle ones twice) and above it (taken as 4).
STEPS = (0, 1, 1, 2, 2, 3, 3, 4, 5, 7)


@pytest.mark.parametrize("w,h,max_w,max_h,sizes,grey_bits,ks", [
    # every step; widths and heights that are and are not multiples of the cells
    (8, 8, 64, 40, [(36, 21), (64, 40), (20, 7), (4, 18), (48, 33)], 8, STEPS),
    (8, 16, 96, 40, [(92, 37), (64, 24)], 10, (1, 2, 3)),
])
def test_steps_fuzz_against_reference(w, h, max_w, max_h, sizes, grey_bits, ks, rng):
    """The random broken streams of :func:`test_fuzz_against_reference` with
    a random step per frame (and per move): the cells' means, partial cells
    at the right and bottom edges, frames of unknown height after errors."""
    prng = random.Random(int(rng.integers(2 ** 32)))
    dut = VideoFrontEnd(max_width=max_w, max_height=max_h, win_w=w, win_h=h, grey_bits=grey_bits)
    beats, ctls = fuzz_stream(prng, w, h, max_w // 4, max_h, 14, sizes, ks)
    fw, fh = max(sizes)
    res = simulate(dut, beats, ctls, prng, idle=0.2, stall=0.25, big_stall=0.3, churn=0.03,
                   mover=random_moves(fw, fh, w, h, ks, dut.decim_max))
    model = check_against_model(dut, beats, ctls, res)
    assert sum(model.errors.values()) > 0 and model.frame_count > 0 and len(res["big"]) > 0, \
        "the stream must exercise errors, complete frames and captures"
    steps = {c["k"] for c in model.captures}
    assert len(steps) >= 3 and steps - {0}, f"captures at steps {steps} only"
    assert model.partial_cells > 0 and model.dones > 0


def step_scenario():
    """Frames of 36 x 37 pixels (neither a multiple of 8 or 16) captured at
    several steps with 8 x 8 windows: per frame the values at its start of
    frame, the changes ``{line: values}`` and the capture expected
    (``pos_x``, ``pos_y``, ``k``, decision line), or None."""
    def v(px, py, k, cap=1):
        return dict(pos_x=px, pos_y=py, pos_k=k, capture=cap)
    return [
        # unknown height (first frame): the last line, 36, is the first of
        # cell row 9: that partial row leaves when the frame turns out to end
        (v(18, 33, 2), {}, (18, 33, 2, 0)),
        # step and capture raised at line 3, before the top row 24 of k = 1
        (v(10, 36, 0, 0), {3: v(20, 40, 1)}, (20, 40, 1, 24)),
        # decided at line 0 at k = 3: a later step does not change it;
        # partial cells at the right (x 32..35) and the bottom (y 32..36)
        (v(30, 70, 3), {5: v(20, 40, 1)}, (30, 70, 3, 0)),
        # k = 7 is taken as decim_max = 4: 3 columns, the last of 4 pixels
        (v(35, 36, 7), {}, (35, 36, 4, 0)),
        # the top row 16 of k = 2 passed at line 20 without capture: none
        (v(10, 96, 2, 0), {20: v(10, 96, 2)}, None),
    ]


@pytest.mark.parametrize("timing", ["none", "random"])
def test_steps_partial_cells_and_unknown_height(timing, rng):
    """Directed frames of :func:`step_scenario`, then a framing error and a
    frame of unknown height whose partial last cell row is flushed at the
    next start of frame, followed at once by a capture of that frame."""
    prng = random.Random(int(rng.integers(2 ** 32)))
    w = h = 8
    fw, fh = 36, 37
    dut = VideoFrontEnd(max_width=64, max_height=fh, win_w=w, win_h=h)
    lines, ctls, moves, expect = [], [], {}, []
    nb = fw // 4
    for sof, changes, e in step_scenario():
        frame = np.array([[[prng.randrange(256) for _ in range(3)] for _ in range(fw)]
                          for _ in range(fh)], dtype=np.uint8)
        for y, vals in changes.items():
            moves[(len(lines) + y) * nb] = vals
        lines += frame_lines(frame)
        c = random_controls(prng, fw, fh, w, h)
        c.update(sof)
        ctls.append(c)
        expect.append(e)
    # an early tlast on line 2, then two frames of 21 lines at k = 3: the
    # first (unknown height) ends inside cell row 2, flushed at the second's
    # start of frame, whose capture starts on its line 0
    bad = frame_lines(np.zeros((3, fw, 3), dtype=np.uint8))
    lines += bad[:2] + [bad[2][:3]]
    ctls.append(default_controls(pos_x=20, pos_y=10, pos_k=1, capture=1))   # aborted
    expect.append((20, 10, 1, 0))
    for _ in range(2):
        frame = np.array([[[prng.randrange(256) for _ in range(3)] for _ in range(fw)]
                          for _ in range(21)], dtype=np.uint8)
        lines += frame_lines(frame)
        ctls.append(default_controls(pos_x=17, pos_y=9, pos_k=3, capture=1, grey_wr=90))
        expect.append((17, 9, 3, 0))
    # 1-beat lines at k = 2: one cell a line, the same accumulator on
    # consecutive clocks
    for _ in range(2):
        frame = np.array([[[prng.randrange(256) for _ in range(3)] for _ in range(4)]
                          for _ in range(21)], dtype=np.uint8)
        lines += frame_lines(frame)
        ctls.append(default_controls(pos_x=2, pos_y=30, pos_k=2, capture=1))
        expect.append((2, 30, 2, 0))
    # a missing start of frame, then a frame of unknown height whose capture
    # (k = 1, top row 20, one column: the cell of x 34, 35) is one pixel of
    # one line, its last, inside a cell row
    lines += [[(0, 0)]]
    frame = np.array([[[prng.randrange(256) for _ in range(3)] for _ in range(fw)]
                      for _ in range(21)], dtype=np.uint8)
    lines += frame_lines(frame)
    ctls.append(default_controls(pos_x=51, pos_y=37, pos_k=1, capture=1))
    expect.append((51, 37, 1, 20))
    lines.append([(0, 1), (0, 0)])
    ctls.append(default_controls())
    beats = flatten_lines(lines)
    kw = dict(idle=0.2, stall=0.25, big_stall=0.4) if timing == "random" else {}
    res = simulate(dut, beats, ctls, prng, moves=moves, **kw)
    model = check_against_model(dut, beats, ctls, res)
    got = {c["sof"]: (c["pos_x"], c["pos_y"], c["k"], c["line"]) for c in model.captures}
    assert got == {n: e for n, e in enumerate(expect) if e is not None}, got
    # the last rows of the first frame and of those after the errors are flushed
    assert model.flushes == 3 and model.partial_cells > 0
    assert res["pulses"]["abort"] == 1 and res["pulses"]["done"] == len(expect) - 2
    assert model.frame_count == len(expect) - 1


def good_frames(prng, fw, fh, n, w, h, positions, step=0):
    """``n`` good frames captured at ``positions`` (None: not captured) at
    step ``2**step``, then a start of frame."""
    lines, ctls = [], []
    for k in range(n):
        frame = np.array([[[prng.randrange(256) for _ in range(3)] for _ in range(fw)]
                          for _ in range(fh)], dtype=np.uint8)
        lines += frame_lines(frame)
        c = random_controls(prng, fw, fh, w, h)
        px, py = positions[k] or (0, 0)
        c.update(capture=int(positions[k] is not None), pos_x=px, pos_y=py, pos_k=step)
        ctls.append(c)
    lines.append([(0, 1), (0, 0)])
    ctls.append(default_controls())
    return flatten_lines(lines), ctls


@pytest.mark.parametrize("grey_bits", [8, 10])
def test_latency_and_full_throughput(grey_bits, rng):
    prng = random.Random(int(rng.integers(2 ** 32)))
    w = h = 8
    dut = VideoFrontEnd(max_width=128, max_height=32, win_w=w, win_h=h, grey_bits=grey_bits)
    beats, ctls = good_frames(prng, 8 * w, 12, 2, w, h, [(w, h), (w + 1, h)])
    res = simulate(dut, beats, ctls, prng)
    check_against_model(dut, beats, ctls, res)
    assert res["t_out"][0] - res["t_in"][0] == dut.latency
    assert res["t_in"] == list(range(res["t_in"][0], res["t_in"][0] + len(beats)))
    assert res["t_out"] == list(range(res["t_out"][0], res["t_out"][0] + len(beats)))
    # first big pixel: the first beat of the frame is in the big window (origin 0, 0)
    assert res["t_big"][0] - res["t_in"][0] == dut.big_latency
    assert res["ready_low"] == 0


@pytest.mark.parametrize("w,h,k", [(8, 8, 0), (16, 8, 0), (8, 8, 1), (8, 8, 2), (8, 8, 3),
                                   (8, 8, 4)])
def test_lines_of_8w_never_stall_the_video(w, h, k, rng):
    """Frame width 8W at 4 pixels a clock with no blanking at all: the FIFO
    must absorb every big-window line at every alignment of its cells, at
    every step, so tready stays high whenever the consumers are always
    ready. The height is not a multiple of the cells: the partial cell row
    at the bottom leaves on the frame's last line (known height; the first
    frame, of unknown height, is not captured: its partial row would be
    flushed at the next start of frame, see ``docs/stream.md``)."""
    prng = random.Random(int(rng.integers(2 ** 32)))
    fw, fh = 8 * w, 2 * h + 5
    dut = VideoFrontEnd(max_width=fw, max_height=fh, win_w=w, win_h=h)
    pos = [None] + [((w + a) << k, (h + 1) << k) for a in range(4)] + [
        (fw - 1, fh - 1), (fw // 2 + 2, fh // 2)]
    beats, ctls = good_frames(prng, fw, fh, len(pos), w, h, pos, k)
    res = simulate(dut, beats, ctls, prng)
    model = check_against_model(dut, beats, ctls, res)
    assert {c["k"] for c in model.captures} == {k} and len(res["big"]) > 0
    assert res["ready_low"] == 0, f"s_axis_video_tready fell {res['ready_low']} times"


@pytest.mark.parametrize("decim_max,pos_k", [(0, 5), (6, 7)])
def test_decim_max_bounds(decim_max, pos_k, rng):
    """``decim_max`` 0 (no step logic but the pass-through) and 6 (cells of
    64 x 64, a frame of partial cells only): ``pos_k`` above it is taken as
    it, exactly as the reference does."""
    prng = random.Random(int(rng.integers(2 ** 32)))
    w = h = 8
    dut = VideoFrontEnd(max_width=64, max_height=24, win_w=w, win_h=h, decim_max=decim_max)
    beats, ctls = good_frames(prng, 36, 21, 3, w, h, [(5, 7), (30, 20), (17, 3)], pos_k)
    res = simulate(dut, beats, ctls, prng, big_stall=0.3)
    model = check_against_model(dut, beats, ctls, res)
    assert {c["k"] for c in model.captures} == {decim_max} and len(res["big"]) > 0
    assert (model.partial_cells > 0) == (decim_max > 0)


def test_slow_big_consumer_back_pressures_video(rng):
    """Lines shorter than 2W clocks and a slow big consumer: the FIFO fills,
    tready falls, nothing is lost."""
    prng = random.Random(int(rng.integers(2 ** 32)))
    w = h = 16
    dut = VideoFrontEnd(max_width=64, max_height=32, win_w=w, win_h=h)
    beats, ctls = good_frames(prng, 32, 16, 3, w, h, [(16, 8), (3, 3), (30, 15)])
    res = simulate(dut, beats, ctls, prng, big_stall=0.6)
    check_against_model(dut, beats, ctls, res)
    assert res["ready_low"] > 0


def test_clear_errors_and_in_sync(rng):
    prng = random.Random(int(rng.integers(2 ** 32)))
    w = h = 8
    dut = VideoFrontEnd(max_width=64, max_height=16, win_w=w, win_h=h)
    good, gc = good_frames(prng, 32, 6, 2, w, h, [(4, 4), (30, 5)])
    good = good[:-2]
    # line 0 of 8 beats, then an early tlast on line 1
    bad = [(1, 1, 0)] + [(k, 0, 0) for k in range(6)] + [(9, 0, 1), (5, 0, 0), (6, 0, 1)]
    beats = good + bad + good
    ctls = gc[:2] + [default_controls(capture=1, pos_x=8, pos_y=4)] + gc[:2] + [default_controls()]
    beats += [(0, 1, 0), (0, 0, 1)]
    clear_at = len(good) + len(bad) + 3
    res = simulate(dut, beats, ctls, prng, clear_at=clear_at)
    check_against_model(dut, beats, ctls, res, clear_at=clear_at)
    assert res["status"]["err_early_tlast"] == 0 and res["status"]["in_sync"] == 1
    res = simulate(dut, beats, ctls, prng)
    check_against_model(dut, beats, ctls, res)
    assert res["status"]["err_early_tlast"] == 1 and res["pulses"]["abort"] == 1


def late_scenario(fw, h):
    """Frames whose position and capture request change in mid-frame, as the
    tracker core's do when its processing of the previous frame ends late:
    per frame the values at the start of frame, the changes ``{line:
    values}`` and the centre the capture must use (None: no capture). Row
    numbers are for ``h = 8``, shifted with ``h``; 40 lines are enough."""
    def v(px, py, cap):
        return dict(pos_x=px, pos_y=py, capture=cap)
    x1, x2, x3 = fw // 2, fw // 4 + 1, 3 * fw // 4 - 2
    d = h - 8
    return [
        # raised before the top row (moved from 28 to 22): captured, new centre
        (v(x1, 36 + d, 0), {10: v(x2, 30 + d, 1)}, (x2, 30 + d)),
        # top row (22) reached without capture, raised afterwards: none ...
        (v(x2, 30 + d, 0), {25: v(x3, 33 + d, 1)}, None),
        # ... but in the next frame, with what is on the inputs at its start
        (v(x3, 33 + d, 1), {}, (x3, 33 + d)),
        # decided at row 4: changes after that do not move the capture
        (v(x1, 12 + d, 1), {6: v(x3, 30 + d, 0), 9: v(x2, 20 + d, 1)}, (x1, 12 + d)),
        # window from row 0: decided at the start of frame, as before
        (v(x2, 4, 0), {1: v(x2, 4, 1)}, None),
        # top row below the frame: waits; the new top row (12) is passed: none
        (v(x1, 100 + d, 0), {20: v(x2, 20 + d, 1)}, None),
        # raised on the very first beat of the top row: captured
        (v(x1, 100 + d, 0), {12: v(x3, 20 + d, 1)}, (x3, 20 + d)),
        # raised on the line after it: too late
        (v(x1, 100 + d, 0), {13: v(x3, 20 + d, 1)}, None),
    ]


def late_stream(prng, fw, fh, w, h):
    """Beats, start-of-frame controls, mid-frame moves (by beat index), the
    frames and the expected capture centres of :func:`late_scenario`."""
    lines, ctls, moves, frames, expect = [], [], {}, [], []
    nb = fw // 4
    for sof, changes, centre in late_scenario(fw, h):
        frame = np.array([[[prng.randrange(256) for _ in range(3)] for _ in range(fw)]
                          for _ in range(fh)], dtype=np.uint8)
        c = random_controls(prng, fw, fh, w, h)
        c.update(sof)
        for y, vals in changes.items():
            moves[(len(lines) + y) * nb] = vals
        lines += frame_lines(frame)
        ctls.append(c)
        frames.append(frame)
        expect.append(centre)
    lines.append([(0, 1), (0, 0)])
    ctls.append(default_controls())
    return flatten_lines(lines), ctls, moves, frames, expect


@pytest.mark.parametrize("fw,h,timing", [(64, 8, "none"), (64, 8, "random"), (4, 8, "none"),
                                         (32, 16, "random")])
def test_position_taken_late(fw, h, timing, rng):
    """``pos_y``/``capture`` changing in mid-frame: before the big window's
    top row they apply to this frame's capture, after it they wait for the
    next frame; once decided the capture does not move. 4-pixel frames have
    1-beat lines: the decision of one line must hold for the next beat."""
    prng = random.Random(int(rng.integers(2 ** 32)))
    w, fh = 8, 40 + (h - 8)
    dut = VideoFrontEnd(max_width=64, max_height=fh, win_w=w, win_h=h)
    beats, ctls, moves, frames, expect = late_stream(prng, fw, fh, w, h)
    kw = dict(idle=0.2, stall=0.25, big_stall=0.3) if timing == "random" else {}
    res = simulate(dut, beats, ctls, prng, moves=moves, **kw)
    model = check_against_model(dut, beats, ctls, res)
    got = {c["sof"]: (c["pos_x"], c["pos_y"]) for c in model.captures}
    assert got == {k: e for k, e in enumerate(expect) if e is not None}, got
    assert all(c["line"] == window_top(c["pos_y"], h) for c in model.captures)
    for k, (f, c, e) in enumerate(zip(frames, ctls, expect)):
        pix = [p for p, s in zip(model.pixels, model.pixel_sof) if s == k]
        if e is None:
            assert not pix, f"frame {k}: {len(pix)} pixels without a capture"
            continue
        grey = grey_model(f, (c["grey_wr"], c["grey_wg"], c["grey_wb"]))
        ref = big_window_pixels(grey, e[0], e[1], w, h)
        assert len(ref) > 0
        assert [(p[0], p[1], p[2], p[3]) for p in pix] == \
            [(int(r["grey"]), int(r["col"]), int(r["row"]), bool(r["in_win"])) for r in ref], \
            f"frame {k}"
        assert [p[4] for p in pix] == [True] + [False] * (len(pix) - 1)
        assert [p[5] for p in pix] == [False] * (len(pix) - 1) + [True]
    assert res["pulses"]["done"] == sum(e is not None for e in expect)
    assert res["pulses"]["abort"] == 0 and model.frame_count == len(frames)


@pytest.mark.parametrize("kw,exc,match", [
    (dict(max_width=4094), ValueError, "max_width=4094"),
    (dict(max_width=4), ValueError, "max_width=4"),
    (dict(max_width=8192), ValueError, "max_width=8192"),
    (dict(max_width=64.0), TypeError, "max_width=64.0"),
    (dict(max_height=0), ValueError, "max_height=0"),
    (dict(max_height=4096), ValueError, "max_height=4096"),
    (dict(win_w=48), ValueError, "win_w=48"),
    (dict(win_h=4), ValueError, "win_h=4"),
    (dict(win_w=2048), ValueError, "win_w=2048"),
    (dict(win_h="64"), TypeError, "win_h='64'"),
    (dict(win_w=True), TypeError, "win_w=True"),
    (dict(grey_bits=12), ValueError, "grey_bits=12"),
    (dict(decim_max=7), ValueError, "decim_max=7"),
    (dict(decim_max=-1), ValueError, "decim_max=-1"),
    (dict(decim_max=2.0), TypeError, "decim_max=2.0"),
    (dict(decim_max=True), TypeError, "decim_max=True"),
])
def test_bad_parameters(kw, exc, match):
    with pytest.raises(exc, match=match):
        VideoFrontEnd(**kw)


def test_properties():
    d = VideoFrontEnd()
    assert d.fifo_depth == 2 * 64 // 4 + 2
    assert d.latency == 4 and d.big_latency == 9
    assert d.decim_max == FixedParams.decim_max and len(d.pos_k) == DECIM_WIDTH
    assert all(hasattr(d, k) for k in CONTROL_FIELDS)
    assert VideoFrontEnd(decim_max=0).decim_max == 0 and VideoFrontEnd(decim_max=6).decim_max == 6
