# SPDX-License-Identifier: BSD-2-Clause
"""The test bench of cocotb_tests/frontend_tb.py: the parameters, the TB class
driving and checking the emitted front end against its model, and the helpers
that build frames, positions and segments.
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
from rtl.spec.params import BOX_SIZE_WIDTH, X_WIDTH, Y_WIDTH
from cocotb_tests.tbutil import pauses as shared_pauses
from rtl.stream.box_model import (beats_to_frame, big_window_pixels, draw_box,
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
#: Width of each control input (the front end's signature, from the frame limits).
CTL_BITS = dict(grey_wr=8, grey_wg=8, grey_wb=8, pos_x=X_WIDTH, pos_y=Y_WIDTH, capture=1,
                box_en=1, box_x=X_WIDTH, box_y=Y_WIDTH, box_w=BOX_SIZE_WIDTH,
                box_h=BOX_SIZE_WIDTH, box_thick=2, box_colour=24)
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
        dut.soft_reset.value = 0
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

    async def soft_resets(self, p):
        """Pulse ``soft_reset`` for one clock with probability ``p`` a clock;
        the clocks go to ``self.soft_at``."""
        dut = self.dut
        self.soft_at = []
        clk = 0
        while True:
            pulse = int(self.prng.random() < p)
            dut.soft_reset.value = pulse
            await RisingEdge(dut.clk)
            if pulse:
                self.soft_at.append(clk)
            clk += 1

    async def run(self, segments, idle="none", bp="none", big="always", soft_p=0.0):
        """Send the segments, wait for everything and check it. With
        ``soft_p``, soft resets at random clocks: only the video, the framing
        and the counters are checked (the capture is what they reset)."""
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
        sr = cocotb.start_soon(self.soft_resets(soft_p)) if soft_p else None
        await self.send(lines)
        await self.source.wait()
        if sr is not None:
            sr.cancel()
            self.dut.soft_reset.value = 0
        await self.drain(len(lines), sum(len(l) for l in lines))
        mon.cancel()
        drv.cancel()
        self.source.clear_pause_generator()
        self.sink.clear_pause_generator()
        out = self.out_lines()
        model = self.check_model(lines, self.ctls, out, self.seen, big=not soft_p)
        self.checked = self.check_good(segments, out, model) if not soft_p else 0
        return model

    # -- checks --

    def check_model(self, lines, ctls, out, seen, big=True):
        """Bit-exact against the beat-level reference, which is given the
        ``pos_x``/``pos_y``/``capture`` values ``seen`` with every beat
        (without ``big``: the video and the status only); returns the model."""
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
        self.check_status(model)
        if not big:
            return model
        exp = [tuple(int(x) for x in p) for p in model.delivered()]
        if self.big != exp:
            j = next((j for j, (a, b) in enumerate(zip(self.big, exp)) if a != b),
                     min(len(self.big), len(exp)))
            raise AssertionError(self.msg(f"big pixel {j} differs: got "
                                          f"{self.big[j] if j < len(self.big) else None}, want "
                                          f"{exp[j] if j < len(exp) else None} "
                                          f"({len(self.big)}/{len(exp)} pixels)"))
        assert self.pulses["abort"] == model.aborts, self.msg(f"{self.pulses['abort']} aborts, "
                                                              f"model {model.aborts}")
        assert self.pulses["done"] == sum(p[5] for p in exp), self.msg("big_done count")
        return model

    def check_status(self, model):
        """Error counters, frame count and size, sync and ``eof`` against the model."""
        st = self.status()
        for name, port in zip(ERROR_NAMES, ERROR_PORTS):
            assert st[port] == model.errors[name], self.msg(f"{port} = {st[port]}, "
                                                             f"model {model.errors[name]}")
        got = (st["frame_count"], st["frame_w"], st["frame_h"], st["in_sync"])
        ref = (model.frame_count, model.frame_w, model.frame_h, int(model.in_sync))
        assert got == ref, self.msg(f"frame_count/w/h/in_sync {got}, model {ref}")
        assert self.pulses["eof"] == model.eofs, self.msg(f"{self.pulses['eof']} eof, "
                                                          f"model {model.eofs}")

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
