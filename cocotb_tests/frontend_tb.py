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
saw on every beat.

Every output beat is compared with :class:`rtl.stream.frontend_model.FrontEndModel`
(which also gives the counters and the big-window stream), and every good
frame independently with the numpy models: ``draw_box`` (or an exact copy),
``big_window_pixels`` and the clamped read-back of the tracking window
against ``window_model.extract_window``.

Parameters arrive in ``COCOTB_PARAMS``: max_width, max_height, win_w, win_h,
seed, sizes (list of [w, h]), latency, big_latency, fifo_depth, full_4k.
"""

import itertools
import logging
import random
from collections import Counter

import cocotb
import numpy as np
from cocotb.clock import Clock
from cocotb.triggers import ClockCycles, FallingEdge, RisingEdge
from cocotbext.axi import AxiStreamBus, AxiStreamFrame, AxiStreamSink, AxiStreamSource

from rtl.flow.simulators import cocotb_params
from cocotb_tests.tbutil import pauses as shared_pauses
from rtl.stream.box_model import (beats_to_frame, big_window_pixels, draw_box, frame_to_beats,
                                  read_back_window)
from rtl.stream.frontend import ERROR_PORTS, big_layout
from rtl.stream.frontend_model import (CONTROL_FIELDS, ERROR_NAMES, LINE_FIELDS, FrontEndModel,
                                       default_controls, frame_lines, window_top)
from rtl.stream.grey_model import grey_model
from rtl.stream.window_model import clamp_position, extract_window

#: Bus prefixes of the video interfaces in the emitted Verilog: Amaranth names
#: the members of interface ``s_axis_video`` ``s_axis_video__<member>``, and
#: cocotbext-axi joins prefix and signal with ``_``.
S_VIDEO, M_VIDEO = "s_axis_video_", "m_axis_video_"

P = cocotb_params()
W, H = P.get("win_w", 64), P.get("win_h", 64)
MAX_W, MAX_H = P.get("max_width", 4096), P.get("max_height", 2160)
SEED = P.get("seed", 1)
SIM = P.get("sim", "")
FIELDS = {name: (f.offset, f.width) for name, f in big_layout(W, H)}
CTL_BITS = dict(grey_wr=8, grey_wg=8, grey_wb=8, pos_x=13, pos_y=12, capture=1, box_en=1,
                box_x=13, box_y=12, box_w=12, box_h=12, box_thick=2, box_colour=24)
#: The controls latched at the start of frame only.
SOF_FIELDS = tuple(k for k in CONTROL_FIELDS if k not in LINE_FIELDS)


def line_part(c):
    """The ``pos_x``, ``pos_y``, ``capture`` values of a control set."""
    return {k: int(c[k]) for k in LINE_FIELDS}


def decode_big(v):
    return tuple((v >> off) & ((1 << wd) - 1) for off, wd in
                 (FIELDS[k] for k in ("grey", "col", "row", "in_win", "first", "last")))


def pauses(kind, prng):
    """The shared patterns (``tbutil.pauses``) with a 30 % random pause rate."""
    return shared_pauses(kind, prng, p=0.3)


def colour_rgb(c):
    return (c >> 16) & 255, (c >> 8) & 255, c & 255


class Segment:
    """Lines of one frame (good or broken) with the controls of its starts of
    frame; ``good`` frames are checked against the numpy models.

    ``changes`` maps a line number to new ``pos_x``/``pos_y``/``capture``
    values, put on the inputs just before that line's first beat;
    ``expect`` is the centre the capture must use and whether there is one
    (``pos_x``, ``pos_y``, ``capture``), by default the start-of-frame ones.
    """

    def __init__(self, lines, ctls, frame=None, changes=None, expect=None):
        self.lines, self.ctls, self.frame = lines, ctls, frame
        self.changes = changes or {}
        self.expect = expect if expect is not None else (line_part(ctls[0]) if ctls else None)


class TB:
    def __init__(self, dut, seed):
        self.dut = dut
        self.seed = seed
        self.prng = random.Random(seed)
        self.rng = np.random.default_rng(seed)
        cocotb.start_soon(Clock(dut.clk, 10, unit="ns").start())
        self.source = AxiStreamSource(AxiStreamBus.from_prefix(dut, S_VIDEO), dut.clk,
                                      dut.rst, byte_lanes=1)
        self.sink = AxiStreamSink(AxiStreamBus.from_prefix(dut, M_VIDEO), dut.clk,
                                  dut.rst, byte_lanes=1)
        for x in (self.source, self.sink):
            x.log.setLevel(logging.WARNING)
        self.ctls = [default_controls()]
        self.n_sof = 0
        self.seen = []
        self.big = []
        self.pulses = Counter()
        self.set_controls(default_controls())
        dut.clear_errors.value = 0
        dut.big__ready.value = 0
        self.sched = None
        cocotb.start_soon(self._sof_watch())
        for sig, name in ((dut.big_done, "done"), (dut.big_abort, "abort"), (dut.eof, "eof")):
            cocotb.start_soon(self.count_rises(sig, name))

    def msg(self, text):
        return f"{text} (seed {self.seed})"

    def set_controls(self, c):
        for k, v in c.items():
            getattr(self.dut, k).value = int(v)

    async def reset(self, cycles=4):
        self.dut.rst.value = 1
        await ClockCycles(self.dut.clk, cycles)
        self.dut.rst.value = 0
        await RisingEdge(self.dut.clk)

    async def _sof_watch(self):
        """After each ``sof`` pulse, offer the start-of-frame-only controls of
        the next start of frame (a run of back-to-back starts of frame is one
        pulse)."""
        while True:
            await FallingEdge(self.dut.sof)
            self.n_sof += 1
            sched = self.sched or self.ctls
            nxt = sched[self.n_sof] if self.n_sof < len(sched) else self.garbage()
            self.set_controls({k: nxt[k] for k in SOF_FIELDS})

    def garbage(self):
        return {k: self.prng.randrange(1 << CTL_BITS[k]) for k in SOF_FIELDS}

    # -- pos_x, pos_y, capture --

    @staticmethod
    def line_schedule(segments):
        """``{n: values}``: the ``pos_x``/``pos_y``/``capture`` values to put
        on the inputs once ``n`` beats have been taken, i.e. just before beat
        ``n`` (each start of frame's own values, the segments' changes)."""
        sched, cur, n = {}, None, 0
        for s in segments:
            k = 0
            for y, line in enumerate(s.lines):
                for j, (_, u) in enumerate(line):
                    vals = None
                    if u:
                        vals = line_part(s.ctls[k])
                        k += 1
                    elif j == 0 and y in s.changes:
                        vals = line_part(s.changes[y])
                    if vals is not None and vals != cur:
                        sched[n] = cur = vals
                    n += 1
        return sched

    async def line_driver(self, sched, lines=None):
        """Apply ``sched`` (see :meth:`line_schedule`) as the beats are taken
        and record, per taken beat, the ``pos_x``/``pos_y``/``capture``
        values it was taken with in ``self.seen``.

        With ``lines`` (the lines sent) a reset is allowed: the source drops
        the rest of the line it was sending, so the count moves on to the
        next line's first beat."""
        dut = self.dut
        self.seen = []
        if 0 in sched:
            self.set_controls(sched[0])
        starts = set(itertools.accumulate(map(len, lines or []), initial=0))
        n = 0
        in_rst = False
        while True:
            await RisingEdge(dut.clk)
            if dut.rst.value:
                if lines is not None and not in_rst and n not in starts:
                    nxt = min(k for k in starts if k > n)
                    due = [k for k in sched if n < k <= nxt]
                    if due:
                        self.set_controls(sched[max(due)])
                    n = nxt
                in_rst = True
                continue
            in_rst = False
            if dut.s_axis_video__tvalid.value and dut.s_axis_video__tready.value:
                self.seen.append({k: int(getattr(dut, k).value) for k in LINE_FIELDS})
                n += 1
                if n in sched:
                    # written after the edge: beat n is taken with them
                    self.set_controls(sched[n])

    # -- the big stream --

    async def big_monitor(self, kind):
        """Drive ``big.ready`` by pattern and record the pixels taken. Sleeps
        while ``big.valid`` is low (most of a frame) instead of polling."""
        pat = pauses(kind, self.prng)
        dut = self.dut
        cur = None
        valid = False
        while True:
            if not valid:
                await RisingEdge(dut.big__valid)
            ready = 0 if (pat is not None and next(pat)) else 1
            if ready != cur:
                dut.big__ready.value = cur = ready
            await RisingEdge(dut.clk)
            valid = bool(dut.big__valid.value)
            if valid and ready and not dut.rst.value:
                self.big.append(decode_big(int(dut.big__payload.value)))

    async def count_rises(self, sig, name):
        """Count pulses; the front end's pulses are never on two clocks in a
        row here (one capture ends a frame, aborts need a live capture)."""
        while True:
            await RisingEdge(sig)
            self.pulses[name] += 1

    # -- running a stream --

    async def send(self, lines):
        for line in lines:
            await self.source.send(AxiStreamFrame([w for w, _ in line], tuser=[u for _, u in line]))

    async def drain(self, n_lines, n_beats):
        """Wait until ``n_lines`` output lines arrived and the big stream rested."""
        limit = 40 * n_beats + 200_000
        waited = 0
        while self.sink.count() < n_lines:
            await ClockCycles(self.dut.clk, 100)
            waited += 100
            assert waited < limit, self.msg(f"only {self.sink.count()} of {n_lines} lines came out")
        last = -1
        while len(self.big) != last:
            last = len(self.big)
            await ClockCycles(self.dut.clk, 16 * P.get("fifo_depth", 40) + 200)

    def out_lines(self):
        out = []
        while not self.sink.empty():
            f = self.sink.recv_nowait(compact=False)
            out.append(list(zip(f.tdata, f.tuser)))
        return out

    def status(self):
        return {k: int(getattr(self.dut, k).value)
                for k in ERROR_PORTS + ("frame_count", "frame_w", "frame_h", "in_sync")}

    async def run(self, segments, idle="none", bp="none", big="always"):
        """Send the segments, wait for everything and check it."""
        lines = [l for s in segments for l in s.lines]
        self.ctls = [c for s in segments for c in s.ctls]
        self.n_sof = 0
        self.big.clear()
        self.pulses.clear()
        self.set_controls(self.ctls[0])
        self.source.set_pause_generator(pauses(idle, self.prng))
        self.sink.set_pause_generator(pauses(bp, self.prng))
        mon = cocotb.start_soon(self.big_monitor(big))
        drv = cocotb.start_soon(self.line_driver(self.line_schedule(segments)))
        await self.send(lines)
        await self.source.wait()
        await self.drain(len(lines), sum(len(l) for l in lines))
        mon.cancel()
        drv.cancel()
        self.source.clear_pause_generator()
        self.sink.clear_pause_generator()
        out = self.out_lines()
        model = self.check_model(lines, self.ctls, out, self.seen)
        self.checked = self.check_good(segments, out, model)
        return model

    # -- checks --

    def check_model(self, lines, ctls, out, seen):
        """Bit-exact against the beat-level reference, which is given the
        ``pos_x``/``pos_y``/``capture`` values ``seen`` with every beat;
        returns the model."""
        model = FrontEndModel(MAX_W, MAX_H, W, H)
        k = i = 0
        want = []
        assert len(seen) == sum(map(len, lines)), self.msg(f"{len(seen)} beats seen")
        for line in lines:
            wl = []
            for j, (wd, u) in enumerate(line):
                if u:
                    assert seen[i] == line_part(ctls[k]), \
                        self.msg(f"start of frame {k} taken with {seen[i]}")
                c = ctls[k] if u else seen[i]
                wl.append((model.beat(wd, u, int(j == len(line) - 1), c), u))
                k += u
                i += 1
            want.append(wl)
        assert len(out) == len(want), self.msg(f"{len(out)} output lines for {len(want)} input lines")
        for i, (g, e) in enumerate(zip(out, want)):
            if g != e:
                j = next((j for j, (a, b) in enumerate(zip(g, e)) if a != b), min(len(g), len(e)))
                raise AssertionError(self.msg(f"output line {i} differs at beat {j} "
                                              f"(lengths {len(g)}/{len(e)})"))
        exp = [tuple(int(x) for x in p) for p in model.delivered()]
        if self.big != exp:
            j = next((j for j, (a, b) in enumerate(zip(self.big, exp)) if a != b),
                     min(len(self.big), len(exp)))
            raise AssertionError(self.msg(f"big pixel {j} differs: got "
                                          f"{self.big[j] if j < len(self.big) else None}, want "
                                          f"{exp[j] if j < len(exp) else None} "
                                          f"({len(self.big)}/{len(exp)} pixels)"))
        st = self.status()
        for name, port in zip(ERROR_NAMES, ERROR_PORTS):
            assert st[port] == model.errors[name], self.msg(f"{port} = {st[port]}, "
                                                             f"model {model.errors[name]}")
        got = (st["frame_count"], st["frame_w"], st["frame_h"], st["in_sync"])
        ref = (model.frame_count, model.frame_w, model.frame_h, int(model.in_sync))
        assert got == ref, self.msg(f"frame_count/w/h/in_sync {got}, model {ref}")
        assert self.pulses["abort"] == model.aborts, self.msg(f"{self.pulses['abort']} aborts, "
                                                              f"model {model.aborts}")
        assert self.pulses["done"] == sum(p[5] for p in exp), self.msg("big_done count")
        assert self.pulses["eof"] == model.eofs, self.msg(f"{self.pulses['eof']} eof, "
                                                          f"model {model.eofs}")
        return model

    def check_good(self, segments, out, model):
        """Good frames against draw_box / big_window_pixels / extract_window;
        ``out`` and the model start with the first segment. Returns how many
        frames were checked."""
        line = sof = 0
        pix = np.array(self.big, dtype=object) if self.big else None
        owner = np.array(model.pixel_sof[:len(self.big)])
        decided = {d["sof"]: d for d in model.captures}
        checked = 0
        for s in segments:
            if s.frame is not None:
                c = s.ctls[0]
                e = s.expect
                f = s.frame
                fh, fw = f.shape[:2]
                got = beats_to_frame([[wd for wd, _ in l] for l in out[line:line + fh]])
                want = (draw_box(f, c["box_x"], c["box_y"], c["box_w"], c["box_h"],
                                 c["box_thick"] + 1, colour_rgb(c["box_colour"]))
                        if c["box_en"] else f)
                if not np.array_equal(got, want):
                    ys, xs = np.nonzero((got != want).any(axis=2))
                    raise AssertionError(self.msg(f"frame at line {line}: {len(ys)} pixels "
                                                  f"differ, first at ({xs[0]}, {ys[0]})"))
                grey = grey_model(f, (c["grey_wr"], c["grey_wg"], c["grey_wb"]))
                ref = big_window_pixels(grey, e["pos_x"], e["pos_y"], W, H) if e["capture"] else []
                if e["capture"] and window_top(e["pos_y"], H) < fh:
                    d = decided.get(sof)
                    assert d is not None and (d["pos_x"], d["pos_y"]) == (e["pos_x"], e["pos_y"]) \
                        and d["line"] == window_top(e["pos_y"], H), \
                        self.msg(f"frame at line {line}: capture decided as {d}, expected {e}")
                cap = [tuple(p) for p in pix[owner == sof]] if pix is not None else []
                want_cap = [(int(r["grey"]), int(r["col"]), int(r["row"]), int(r["in_win"]),
                             int(k == 0), int(k == len(ref) - 1)) for k, r in enumerate(ref)]
                assert cap == want_cap, self.msg(f"capture of the frame at line {line} "
                                                 f"({len(cap)}/{len(want_cap)} pixels)")
                if len(ref):
                    cx, cy = clamp_position(e["pos_x"], e["pos_y"], fw, fh)
                    if abs(cx - e["pos_x"]) <= W // 2 and abs(cy - e["pos_y"]) <= H // 2:
                        win = read_back_window(ref, cx, cy, e["pos_x"], e["pos_y"], W, H, fw, fh)
                        np.testing.assert_array_equal(win, extract_window(grey, cx, cy, W, H),
                                                      err_msg=self.msg("tracking window read-back"))
                checked += 1
            line += len(s.lines)
            sof += sum(u for l in s.lines for _, u in l)
        return checked


# -- stream construction --

def random_frame(rng, fw, fh):
    return rng.integers(0, 256, (fh, fw, 3), dtype=np.uint8)


def window_positions(fw, fh):
    """Corners, edges, partly outside, misaligned and inside."""
    return [(0, 0), (fw - 1, fh - 1), (0, fh - 1), (fw - 1, 0), (fw // 2 + 1, 0),
            (fw // 2 + 2, fh - 1), (fw + W // 2, fh // 2), (fw // 2 + 3, fh + H // 2),
            (W + 1, H + 2), (fw // 2, fh // 2), (3, fh // 2 + 1)]


def controls_for(prng, fw, fh, pos, capture=1):
    return default_controls(
        grey_wr=prng.randrange(256), grey_wg=prng.randrange(256), grey_wb=prng.randrange(256),
        pos_x=pos[0], pos_y=pos[1], capture=capture, box_en=int(prng.random() < 0.75),
        box_x=prng.randrange(fw + 8), box_y=prng.randrange(fh + 8),
        box_w=prng.randrange(1, fw + 16), box_h=prng.randrange(1, fh + 16),
        box_thick=prng.randrange(4), box_colour=prng.randrange(1 << 24))


def good_segment(tb, fw, fh, pos, capture=1):
    f = random_frame(tb.rng, fw, fh)
    return Segment(frame_lines(f), [controls_for(tb.prng, fw, fh, pos, capture)], frame=f)


def tail_segment(fw):
    """A start of frame and one line: completes a frame of unknown height."""
    return Segment([[(0, 1)] + [(0, 0)] * (fw // 4 - 1)], [default_controls()])


def sizes():
    return [tuple(s) for s in P.get("sizes", [[64, 16]])]


# -- tests --

GOOD_CASES = ["s0_none", "s0_random", "s0_bursty", "s1_none", "s1_random", "s1_bursty", "s2_random"]
PATTERNS = {"none": ("none", "none", "always"), "random": ("random", "random", "random"),
            "bursty": ("bursty", "alternate", "slow")}


@cocotb.test(skip=P.get("full_4k_only", False))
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


@cocotb.test(skip=P.get("full_4k_only", False))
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


@cocotb.test(skip=P.get("full_4k_only", False))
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


@cocotb.test(skip=P.get("full_4k_only", False))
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


@cocotb.test(skip=P.get("full_4k_only", False))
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
                       changes={y: dict(pos_x=v[0], pos_y=v[1], capture=v[2])
                                for y, v in changes.items()})

    def at(x, top, cap=1):
        return (x, top + H, cap)      # centre whose window's top row is `top`

    def want(v=None):
        return dict(pos_x=v[0], pos_y=v[1], capture=v[2]) if v else dict.fromkeys(LINE_FIELDS, 0)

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


@cocotb.test(skip=P.get("full_4k_only", False))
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


@cocotb.test(skip=P.get("full_4k_only", False))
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


@cocotb.test(skip=P.get("full_4k_only", False))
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


@cocotb.test(skip=not P.get("full_4k", False))
async def full_4k_frame(dut):
    """One 3840x2160 frame at full rate (no idle, m_axis and big always
    ready): every output pixel against draw_box, the big window bit-exact,
    and s_axis_video.tready never falls."""
    fw, fh = 3840, 2160
    tb = TB(dut, SEED + 7000)
    await tb.reset()
    fell = []

    async def watch_ready():
        while True:
            await FallingEdge(dut.s_axis_video__tready)
            if not dut.rst.value:
                fell.append(1)

    f = random_frame(tb.rng, fw, fh)
    pos = (1234 + 2, 777)            # big-window origin at x = 1172: lines span 33 beats
    c = default_controls(grey_wr=90, grey_wg=140, grey_wb=60, pos_x=pos[0], pos_y=pos[1],
                         capture=1, box_en=1, box_x=2000, box_y=1000, box_w=301, box_h=200,
                         box_thick=3, box_colour=0x20E040)
    tb.ctls = [c, default_controls()]
    tb.n_sof = 0
    tb.set_controls(c)
    lines = frame_to_beats(f)
    frames = [AxiStreamFrame(l, tuser=[1] + [0] * (len(l) - 1) if y == 0 else 0)
              for y, l in enumerate(lines)]
    frames.append(AxiStreamFrame([0] * (fw // 4), tuser=[1] + [0] * (fw // 4 - 1)))
    mon = cocotb.start_soon(tb.big_monitor("always"))
    cocotb.start_soon(watch_ready())
    for fr in frames:
        await tb.source.send(fr)
    await tb.source.wait()
    await tb.drain(len(frames), (fh + 1) * fw // 4)
    mon.cancel()
    assert not fell, tb.msg(f"s_axis_video.tready fell {len(fell)} times")
    out = []
    while not tb.sink.empty():
        out.append(tb.sink.recv_nowait(compact=False))
    assert len(out) == fh + 1, tb.msg(f"{len(out)} lines")
    assert all(fr.tuser[0] == 1 and not any(fr.tuser[1:]) for fr in (out[0], out[-1]))
    assert not any(any(fr.tuser) for fr in out[1:-1]), tb.msg("tuser moved")
    got = beats_to_frame([fr.tdata for fr in out[:fh]])
    want = draw_box(f, c["box_x"], c["box_y"], c["box_w"], c["box_h"], c["box_thick"] + 1,
                    colour_rgb(c["box_colour"]))
    bad = (got != want).any(axis=2)
    assert not bad.any(), tb.msg(f"{bad.sum()} output pixels differ")
    grey = grey_model(f, (c["grey_wr"], c["grey_wg"], c["grey_wb"]))
    ref = big_window_pixels(grey, pos[0], pos[1], W, H)
    want_cap = [(int(r["grey"]), int(r["col"]), int(r["row"]), int(r["in_win"]),
                 int(k == 0), int(k == len(ref) - 1)) for k, r in enumerate(ref)]
    assert len(ref) == 4 * W * H
    assert tb.big == want_cap, tb.msg(f"big window ({len(tb.big)} pixels)")
    win = read_back_window(ref, pos[0], pos[1], pos[0], pos[1], W, H, fw, fh)
    np.testing.assert_array_equal(win, extract_window(grey, pos[0], pos[1], W, H))
    st = tb.status()
    assert (st["frame_count"], st["frame_w"], st["frame_h"]) == (1, fw, fh), tb.msg(f"{st}")
    assert sum(st[n] for n in ERROR_PORTS) == 0 and tb.pulses["done"] == 1, tb.msg(f"{st}")
    assert tb.pulses["eof"] == 1
