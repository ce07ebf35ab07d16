# SPDX-License-Identifier: BSD-2-Clause
"""cocotb regression of the emitted :class:`rtl.stream.frontend.VideoFrontEnd`.

cocotbext-axi drives ``s_axis_video`` and takes ``m_axis_video`` (one 96-bit
beat is one "byte": ``byte_lanes=1``, ``tuser`` per beat); a small driver and
monitor serve the ``big`` stream. The controls latched at the start of frame
only (grey weights, box) are changed right after every start of frame is
taken (the front end must have latched the previous values). ``pos_x``,
``pos_y`` and ``capture``, which the front end takes up to the big window's
top row, follow a schedule of beats instead: each frame's values are put on
the inputs just before its start of frame, and a segment may change them at
the start of any of its lines; the reference is fed the values the front end
saw on every beat. ``pos_k`` (latched with them) stays 0 here: the sampling
steps are checked against the reference in ``tests/rtl/stream``.

Every output beat is compared with :class:`rtl.stream.frontend_model.FrontEndModel`
(which also gives the counters and the big-window stream), and every good
frame independently with the numpy models: ``draw_box`` (or an exact copy),
``big_window_pixels`` and the clamped read-back of the tracking window
against ``window_model.extract_window``.

Parameters arrive in ``COCOTB_PARAMS``: max_width, max_height, win_w, win_h,
seed, sizes (list of [w, h]), latency, big_latency, fifo_depth.
"""

import cocotb
from cocotb.triggers import ClockCycles, FallingEdge, RisingEdge

from cocotb_tests.frontend_bench import (H, M_VIDEO, MAX_H, MAX_W, P, S_VIDEO, SEED, SIM, TB,
                                         Segment, W, controls_for, good_segment, pauses,
                                         random_frame, sizes, tail_segment, window_positions)
from rtl.stream.frontend import ERROR_PORTS
from rtl.stream.frontend_model import FrontEndModel, LINE_FIELDS, frame_lines


GOOD_CASES = ["s0_none", "s0_random", "s0_bursty", "s1_none", "s1_random", "s1_bursty", "s2_random"]
PATTERNS = {"none": ("none", "none", "always"), "random": ("random", "random", "random"),
            "bursty": ("bursty", "alternate", "slow")}


@cocotb.test()
@cocotb.parametrize(case=GOOD_CASES)
async def good_frames(dut, case):
    """Frames of one size with windows at corners, edges, partly outside;
    random weights, boxes and idle/back-pressure patterns."""
    si, pat = case.split("_")
    fw, fh = sizes()[int(si[1:])]
    si = int(si[1:])
    tb = TB(dut, SEED + 101 * si + len(pat))
    await tb.reset()
    # every kind of position on the smallest frames; fewer on the bigger ones
    # and where the big window covers most of the frame anyway
    pos = window_positions(fw, fh)
    few = [pos[k] for k in (1, 2, 6, 7, 9)]
    pos = [few if 2 * W >= fw else pos, few, [pos[k] for k in (4, 8)]][si]
    if SIM == "icarus" and fw * fh > 40000:
        pos = pos[:1]     # Icarus runs some 5k clocks a second on this design
    n = len(pos)
    segs = [good_segment(tb, fw, fh, pos[k], capture=int(k != 4)) for k in range(n)]
    segs.append(tail_segment(fw))
    model = await tb.run(segs, *PATTERNS[pat])
    assert model.frame_count == n and sum(model.errors.values()) == 0, tb.msg("good frames")
    assert tb.checked == n, tb.msg(f"{tb.checked} frames checked")
    assert tb.pulses["done"] == sum(1 for s in segs[:-1] if s.ctls[0]["capture"]), tb.msg("done")


def broken(tb, kind, fw, fh):
    """A broken segment of ``kind`` and the error counts it must cause."""
    f = random_frame(tb.rng, fw, fh)
    lines = frame_lines(f)
    c = [controls_for(tb.prng, fw, fh, (fw // 2, fh // 2 + 1))]
    nb = fw // 4
    junk = int(tb.rng.integers(0, 1 << 62))
    if kind == "early_tlast":
        lines[2] = lines[2][:nb // 2]
        return Segment(lines, c), {"early_tlast": 1}
    if kind == "late_tlast":
        lines[2] = lines[2] + [(junk, 0)] * 3
        return Segment(lines, c), {"late_tlast": 1}
    if kind == "long_line":
        lines[0] = lines[0] + [(junk, 0)] * (MAX_W // 4 + 5 - nb)
        return Segment(lines, c), {"late_tlast": 1}
    if kind == "missing_sof":
        lines[0][0] = (lines[0][0][0], 0)
        return Segment(lines, []), {"missing_sof": 1}
    if kind == "mid_sof_line":
        lines[3][nb // 2] = (lines[3][nb // 2][0], 1)
        # the frame it starts has a short line 0: the next line is too long
        return Segment(lines, c + [controls_for(tb.prng, fw, fh, (1, 1), capture=0)]), \
            {"mid_sof": 1, "late_tlast": 1}
    if kind == "mid_sof_start":
        return Segment(lines[:fh // 2], c), {"mid_sof": 1}
    raise ValueError(kind)


BAD_KINDS = ["early_tlast", "late_tlast", "long_line", "missing_sof", "mid_sof_line",
             "mid_sof_start"]


@cocotb.test()
@cocotb.parametrize(kind=BAD_KINDS)
async def bad_stream_recovers(dut, kind):
    """Two good frames, a broken one, two good ones: the error is counted
    once, the capture in progress is abandoned, the output still equals the
    input and the frames after it are captured correctly again."""
    fw, fh = sizes()[0]
    tb = TB(dut, SEED + 7 * BAD_KINDS.index(kind) + 1000)
    await tb.reset()
    pos = window_positions(fw, fh)
    segs = [good_segment(tb, fw, fh, pos[9]), good_segment(tb, fw, fh, pos[0])]
    bad, counts = broken(tb, kind, fw, fh)
    segs += [bad, good_segment(tb, fw, fh, pos[1]), good_segment(tb, fw, fh, pos[8]),
             good_segment(tb, fw, fh, pos[6]), tail_segment(fw)]
    model = await tb.run(segs, "random", "random", "random")
    want = {k: counts.get(k, 0) for k in model.errors}
    assert model.errors == want, tb.msg(f"errors {model.errors}, expected {want}")
    assert tb.checked == 5, tb.msg(f"{tb.checked} good frames checked")
    assert model.in_sync and model.frame_count >= 4, tb.msg(f"frame_count {model.frame_count}")
    # the broken frame was still capturing (its window reaches below the
    # error) except with a missing SOF, which comes after a complete frame
    assert model.aborts == int(kind != "missing_sof"), tb.msg(f"{model.aborts} aborts")


@cocotb.test()
async def missing_sof_height_unknown(dut):
    """First frame after reset (height unknown): more than max_height lines
    without a tuser count as a missing start of frame."""
    tb = TB(dut, SEED + 2000)
    await tb.reset()
    fw = 8
    f = random_frame(tb.rng, fw, MAX_H + 2)
    c = [controls_for(tb.prng, fw, MAX_H, (fw // 2, MAX_H - 2))]
    segs = [Segment(frame_lines(f), c), good_segment(tb, fw, 8, (4, 4)),
            good_segment(tb, fw, 8, (fw - 1, 7)), tail_segment(fw)]
    model = await tb.run(segs, "none", "random", "random")
    assert model.errors == {"early_tlast": 0, "late_tlast": 0, "missing_sof": 1, "mid_sof": 0}
    assert model.aborts == 1 and model.frame_count == 2, tb.msg("aborts / frames")
    assert tb.checked == 2, tb.msg("frames checked")


@cocotb.test()
async def tvalid_gaps(dut):
    """Gaps of tvalid from 1 to 10000 clocks inside lines and between frames
    change nothing."""
    fw, fh = sizes()[0]
    tb = TB(dut, SEED + 3000)
    await tb.reset()
    pos = window_positions(fw, fh)
    segs = [good_segment(tb, fw, fh, pos[k]) for k in (9, 1, 6)] + [tail_segment(fw)]
    model = await tb.run(segs, "gaps", "bursty", "random")
    assert sum(model.errors.values()) == 0 and model.frame_count == 3, tb.msg("gaps")
    assert tb.checked == 3, tb.msg("frames checked")


@cocotb.test()
async def soft_reset_keeps_video(dut):
    """``soft_reset`` pulses at random clocks under random idle clocks,
    back-pressure and big-stream stalls: the video (with its boxes), the
    framing and the counters are exactly as without them (the sink checks
    nothing is lost; ``check_model`` that nothing changed)."""
    fw, fh = sizes()[0]
    tb = TB(dut, SEED + 4000)
    await tb.reset()
    pos = window_positions(fw, fh)
    segs = [good_segment(tb, fw, fh, pos[k]) for k in (9, 1, 6, 2)] + [tail_segment(fw)]
    for s in segs[:-1]:
        s.ctls[0]["box_en"] = 1
    model = await tb.run(segs, "random", "bursty", "random", soft_p=0.01)
    assert len(tb.soft_at) >= 5, tb.msg(f"only {len(tb.soft_at)} soft resets")
    assert sum(model.errors.values()) == 0 and model.frame_count == 4, tb.msg("soft reset")


@cocotb.test()
@cocotb.parametrize(timing=["none", "random"])
async def position_taken_late(dut, timing):
    """The tracker's result for a frame arrives after the next start of
    frame: ``pos_y`` moves and ``capture`` rises partway through a frame.
    Before the big window's top row (line 30, top row 40) the frame is
    captured at the new position; after it (line 50, top row 40) that frame
    is not captured and the next one is; once a capture is decided, later
    changes do not move it."""
    fw, fh = sizes()[0][0], 64
    tb = TB(dut, SEED + 8000 + len(timing))
    await tb.reset()

    def seg(sof, changes, expect):
        f = random_frame(tb.rng, fw, fh)
        c = controls_for(tb.prng, fw, fh, sof[:2], sof[2])
        return Segment(frame_lines(f), [c], frame=f, expect=expect,
                       changes={y: dict(pos_x=v[0], pos_y=v[1], pos_k=0, capture=v[2])
                                for y, v in changes.items()})

    def at(x, top, cap=1):
        return (x, top + H, cap)      # centre whose window's top row is `top`

    def want(v=None):
        return (dict(pos_x=v[0], pos_y=v[1], pos_k=0, capture=v[2]) if v
                else dict.fromkeys(LINE_FIELDS, 0))

    segs = [
        # result ready at line 30, window top row 40: captured, new centre
        seg(at(fw // 2, 44, 0), {30: at(fw // 4 + 1, 40)}, want(at(fw // 4 + 1, 40))),
        # ready at line 50, top row 40 already passed without capture: none
        seg(at(fw // 4 + 1, 40, 0), {50: at(3 * fw // 4, 42)}, want()),
        # the next frame is captured with those values
        seg(at(3 * fw // 4, 42), {}, want(at(3 * fw // 4, 42))),
        # decided at top row 20: the changes at line 30 come too late to move it
        seg(at(fw // 2 + 3, 20), {30: at(5, 40, 0), 35: at(fw - 2, 40)},
            want(at(fw // 2 + 3, 20))),
        tail_segment(fw),
    ]
    model = await tb.run(segs, *PATTERNS[timing])
    assert tb.checked == 4 and model.frame_count == 4, tb.msg("frames checked")
    assert [(d["sof"], d["line"]) for d in model.captures] == [(0, 40), (2, 42), (3, 20)], \
        tb.msg(f"captures {model.captures}")
    assert tb.pulses["done"] == 3 and tb.pulses["abort"] == 0, tb.msg(f"{tb.pulses}")
    assert sum(model.errors.values()) == 0


class FlatMonitor:
    """Every transfer of an AXI4-Stream port as (data, tuser, tlast), with
    ``None`` where a reset happened (transfers during reset do not count)."""

    def __init__(self, dut, prefix):
        self.dut = dut
        self.sig = {k: getattr(dut, f"{prefix}_t{k}") for k in ("data", "user", "last", "valid", "ready")}
        self.beats = []
        self.task = cocotb.start_soon(self._run())

    async def _run(self):
        s = self.sig
        in_rst = False
        while True:
            await RisingEdge(self.dut.clk)
            if self.dut.rst.value:
                if not in_rst:
                    self.beats.append(None)
                in_rst = True
                continue
            in_rst = False
            if s["valid"].value and s["ready"].value:
                self.beats.append((int(s["data"].value), int(s["user"].value), int(s["last"].value)))


@cocotb.test()
async def reset_mid_frame(dut):
    """Reset in the middle of a line of a frame: afterwards the front end is
    out of sync until the next tuser; from then on everything is exact."""
    fw, fh = sizes()[0]
    tb = TB(dut, SEED + 4000)
    await tb.reset()
    pos = window_positions(fw, fh)
    segs = [good_segment(tb, fw, fh, pos[k]) for k in (9, 0, 8, 1, 6)] + [tail_segment(fw)]
    lines = [l for s in segs for l in s.lines]
    tb.ctls = [c for s in segs for c in s.ctls]
    tb.n_sof = 0
    tb.set_controls(tb.ctls[0])
    drv = cocotb.start_soon(tb.line_driver(tb.line_schedule(segs), lines))
    s_mon = FlatMonitor(dut, S_VIDEO)
    m_mon = FlatMonitor(dut, M_VIDEO)
    tb.source.set_pause_generator(pauses("random", tb.prng))
    tb.sink.set_pause_generator(pauses("random", tb.prng))
    mon = cocotb.start_soon(tb.big_monitor("random"))
    await tb.send(lines)
    # reset in the middle of the third frame's middle line
    at = 2 * fw * fh // 4 + (fh // 2) * (fw // 4) + fw // 8
    while len(s_mon.beats) < at:
        await RisingEdge(dut.clk)
    await FallingEdge(dut.clk)    # every monitor is done with the last edge
    dut.rst.value = 1
    tb.big.append(None)           # taken after this are taken after the reset
    await ClockCycles(dut.clk, 3)
    dut.rst.value = 0
    tb.pulses.clear()             # pulses count from the reset, like the gateware
    await tb.source.wait()
    last = -1
    while len(m_mon.beats) != last:
        last = len(m_mon.beats)
        await ClockCycles(dut.clk, 16 * P.get("fifo_depth", 40) + 200)
    mon.cancel()
    drv.cancel()
    pre, post = split_at_reset(s_mon.beats)
    assert len(tb.seen) == len(pre) + len(post), tb.msg("beats seen by the line driver")
    mpre, mpost = split_at_reset(m_mon.beats)
    bpre, bpost = split_at_reset(tb.big)
    # before the reset: a prefix of what went in, short of what was in flight
    model = FrontEndModel(MAX_W, MAX_H, W, H)
    n_sof = 0
    exp_pre = []
    for i, (wd, u, l) in enumerate(pre):
        exp_pre.append((model.beat(wd, u, l, tb.ctls[n_sof] if u else tb.seen[i]), u, l))
        n_sof += u
    assert mpre == exp_pre[:len(mpre)], tb.msg("output before the reset")
    assert len(exp_pre) - len(mpre) <= 6, tb.msg(f"{len(exp_pre) - len(mpre)} beats in flight")
    assert bpre == [tuple(int(x) for x in p) for p in model.pixels[:len(bpre)]], \
        tb.msg("big before the reset")
    assert any(p[4] for p in bpre), tb.msg("captures ran before the reset")
    # after it: exact, from an out-of-sync start, as a fresh reference sees it
    post_lines = to_lines(post)
    out_lines = to_lines(mpost)
    assert sum(map(len, out_lines)) == len(mpost), tb.msg("a partial line after the reset")
    k = next(i for i, l in enumerate(post_lines) if l[0][1])
    assert not any(u for l in post_lines[:k] for _, u in l)
    tb.big = bpost
    model = tb.check_model(post_lines, tb.ctls[n_sof:], out_lines, tb.seen[len(pre):])
    st = tb.status()
    assert st["frame_count"] == 2 and sum(st[n] for n in ERROR_PORTS) == 0, \
        tb.msg(f"after the reset: {st}")
    # the frames after the reset against numpy
    lead = Segment(post_lines[:k], [])
    assert tb.check_good([lead] + segs[3:], out_lines, model) == 2, tb.msg("frames checked")


def split_at_reset(seq):
    """The items before and after the one reset marker (``None``)."""
    assert seq.count(None) == 1, f"{seq.count(None)} reset markers"
    k = seq.index(None)
    return seq[:k], seq[k + 1:]


def to_lines(beats):
    """Flat (data, tuser, tlast) beats to lines of (data, tuser)."""
    lines, cur = [], []
    for wd, u, l in beats:
        cur.append((wd, u))
        if l:
            lines.append(cur)
            cur = []
    if cur:
        lines.append(cur)
    return lines


@cocotb.test()
async def error_counters_saturate_and_clear(dut):
    """65540 starts of frame in a row count 65535 mid-frame SOFs (saturated;
    on Icarus, too slow for that, 300 count 299); the stream recovers, and
    clear_errors zeroes every counter."""
    fw, fh = sizes()[0]
    tb = TB(dut, SEED + 5000)
    await tb.reset()
    # the storm's starts of frame come a clock apart: one long sof pulse,
    # so the controls follow the pulses (sched), not the starts of frame
    c = controls_for(tb.prng, fw, fh, (5, 4), capture=0)
    n = 300 if SIM == "icarus" else 65540
    # the storm's last frame is one beat wide; a 2-beat line after it is too
    # long, which drops sync so that the good frames start afresh
    storm = Segment([[(k, 1) for k in range(n)], [(1, 0), (2, 0)]], [c] * n)
    segs = [storm, good_segment(tb, fw, fh, (5, 4)), good_segment(tb, fw, fh, (fw - 1, 3)),
            tail_segment(fw)]
    tb.sched = [c, segs[1].ctls[0], segs[2].ctls[0], segs[3].ctls[0]]
    model = await tb.run(segs)
    tb.sched = None
    want = min(n - 1, 65535)
    assert model.errors == {"early_tlast": 0, "late_tlast": 1, "missing_sof": 0, "mid_sof": want}
    assert tb.checked == 2 and model.frame_count == 2, tb.msg("recovery after the storm")
    dut.clear_errors.value = 1
    await RisingEdge(dut.clk)
    dut.clear_errors.value = 0
    await RisingEdge(dut.clk)
    assert all(int(getattr(dut, n_).value) == 0 for n_ in ERROR_PORTS), tb.msg("clear")
    assert int(dut.frame_count.value) == 2 and int(dut.in_sync.value) == 1


@cocotb.test()
async def latency(dut):
    """Beat in to beat out is ``latency`` clocks; beat in to its first big
    pixel ``big_latency`` clocks; full rate throughout."""
    fw, fh = sizes()[0]
    tb = TB(dut, SEED + 6000)
    await tb.reset()
    stamps = {"in": [], "out": [], "big": []}

    async def watch():
        cyc = 0
        while True:
            await RisingEdge(dut.clk)
            cyc += 1
            if dut.s_axis_video__tvalid.value and dut.s_axis_video__tready.value:
                stamps["in"].append(cyc)
            if dut.m_axis_video__tvalid.value and dut.m_axis_video__tready.value:
                stamps["out"].append(cyc)
            if dut.big__valid.value and dut.big__ready.value:
                stamps["big"].append(cyc)

    cocotb.start_soon(watch())
    segs = [good_segment(tb, fw, fh, (W, H)), tail_segment(fw)]
    await tb.run(segs)
    lat = stamps["out"][0] - stamps["in"][0]
    assert lat == P["latency"], tb.msg(f"latency {lat}")
    assert stamps["big"][0] - stamps["in"][0] == P["big_latency"], tb.msg("big latency")
    n = len(stamps["in"])
    assert n == sum(len(l) for s in segs for l in s.lines)
    if fw >= 8 * W:   # shorter lines may fill the FIFO (by design)
        assert stamps["in"] == list(range(stamps["in"][0], stamps["in"][0] + n)), tb.msg("input gaps")
        assert stamps["out"] == list(range(stamps["out"][0], stamps["out"][0] + n)), tb.msg("output gaps")
