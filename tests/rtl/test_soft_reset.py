# SPDX-License-Identifier: BSD-2-Clause
"""``COMMAND.soft_reset`` on the whole ``MosseTracker`` in the Amaranth
simulator: it resets the tracking state only, never the video.

A flowing 4-pixel-a-clock stream of small frames, random idle clocks on
``s_axis_video``, random back-pressure on ``m_axis_video`` and soft resets
written over AXI4-Lite at random clocks (some while ``m_axis_video_tready``
is low with a beat waiting, some while patch captures are running). Every
beat that entered leaves unchanged and in order, both video ports obey the
AXI4-Stream handshake (IHI0051 section 2.2.1), and the big-window stream to
the core restarts cleanly after each soft reset. A directed case pins down
what the box does across a soft reset (``docs/stream.md``, "Soft reset").
"""

import numpy as np
from amaranth.sim import Simulator

from rtl.spec.params import FixedParams
from rtl.spec.regmap import by_name
from rtl.stream.box_model import beats_to_frame, draw_box
from rtl.stream.frontend_model import flatten_lines, frame_lines
from rtl.top import MosseTracker

P = FixedParams(win_w=8, win_h=8, psr_exclude=5, gauss_sigma=1.5)
FW, FH = 64, 48
#: ``s_axis_video_*`` / ``m_axis_video_*`` payload members, in sampling order.
PAYLOAD = ("tdata", "tuser", "tlast")


def _word(fields, reg):
    """The 32-bit word of ``reg`` with ``fields`` (name -> value) set."""
    r = by_name(reg)
    word = 0
    for f in r.fields:
        word |= (fields.get(f.name, 0) & ((1 << f.width) - 1)) << f.lsb
    return word


class AxisChecker:
    """AXI4-Stream handshake rules on one port, fed one sample a clock:
    VALID, once high, stays high until READY; the payload is stable while
    VALID && !READY."""

    def __init__(self, name):
        self.name = name
        self.held = None      # payload of a beat offered and not yet taken
        self.transfers = []

    def clock(self, cycle, valid, ready, payload):
        if self.held is not None:
            assert valid, f"{self.name}: TVALID fell without a handshake at clock {cycle}"
            assert payload == self.held, f"{self.name}: payload changed while stalled at {cycle}"
        if valid and ready:
            self.transfers.append(payload)
        self.held = payload if valid and not ready else None


class Bench:
    """One coroutine owns every input of the DUT and samples every output at
    each rising edge of ``aclk`` (values of the clock that ends there)."""

    def __init__(self, dut, rng):
        self.dut, self.rng = dut, rng
        self.cycle = 0
        self.s_chk = AxisChecker("s_axis_video")
        self.m_chk = AxisChecker("m_axis_video")
        self.soft_at = []       # clocks of the soft reset pulse
        self.soft_stalled = 0   # of them, with m_axis_video holding a beat
        self.big = []           # (cycle, payload) of the big-window stream
        self.mon = [getattr(dut, f"s_axis_video_{n}") for n in ("tvalid", "tready") + PAYLOAD]
        self.mon += [getattr(dut, f"m_axis_video_{n}") for n in ("tvalid", "tready") + PAYLOAD]
        fe = dut.frontend
        self.mon += [dut.regs.command_soft_reset, fe.big.valid, fe.big.ready, fe.big.payload]
        self.axi = [getattr(dut, f"s_axi_ctrl_{n}") for n in
                    ("awvalid", "awready", "wvalid", "wready", "bvalid", "bready")]
        self.axi_at_edge = (0,) * 6

    async def tick(self, ctx):
        """One clock: sample at the edge and check the handshakes."""
        assert self.cycle < 100000, "no progress"
        v = await ctx.posedge(self.dut.aclk).sample(*self.mon, *self.axi)
        v, self.axi_at_edge = v[1:-6], v[-6:]
        s, mo, (soft, bv, br, bp) = v[0:5], v[5:10], v[10:]
        self.s_chk.clock(self.cycle, s[0], s[1], tuple(s[2:]))
        self.m_chk.clock(self.cycle, mo[0], mo[1], tuple(mo[2:]))
        if soft:
            self.soft_at.append(self.cycle)
            self.soft_stalled += bool(mo[0] and not mo[1])
        if bv and br:
            self.big.append((self.cycle, {k: int(getattr(bp, k)) for k in
                                          ("col", "row", "first", "last")}))
        self.cycle += 1
        return s[1]

    def axi_write(self, ctx, reg, **fields):
        """Start a write of ``reg``; :meth:`axi_step` carries it on."""
        d = self.dut
        ctx.set(d.s_axi_ctrl_awaddr, by_name(reg).offset)
        ctx.set(d.s_axi_ctrl_wdata, _word(fields, reg))
        ctx.set(d.s_axi_ctrl_wstrb, 0xF)
        ctx.set(d.s_axi_ctrl_awvalid, 1)
        ctx.set(d.s_axi_ctrl_wvalid, 1)

    def axi_step(self, ctx):
        """After a clock of a write: drop AW/W VALID once taken; False once
        the response has been taken in that clock."""
        d = self.dut
        awv, awr, wv, wr, bv, br = self.axi_at_edge
        if awv and awr:
            ctx.set(d.s_axi_ctrl_awvalid, 0)
        if wv and wr:
            ctx.set(d.s_axi_ctrl_wvalid, 0)
        return not (bv and br)

    async def write(self, ctx, reg, **fields):
        """A whole AXI4-Lite write with the video inputs left as they are."""
        self.axi_write(ctx, reg, **fields)
        await self.tick(ctx)
        while self.axi_step(ctx):
            await self.tick(ctx)

    async def start(self, ctx):
        d = self.dut
        ctx.set(d.s_axi_ctrl_bready, 1)
        ctx.set(d.s_axi_ctrl_rready, 1)
        ctx.set(d.m_axis_video_tready, 1)
        for _ in range(2):
            await self.tick(ctx)
        ctx.set(d.aresetn, 1)
        await self.tick(ctx)


def _clock(dut):
    async def clock(ctx):
        while True:
            ctx.set(dut.aclk, 0)
            await ctx.delay(5e-9)
            ctx.set(dut.aclk, 1)
            await ctx.delay(5e-9)
    return clock


def _run(dut, bench_fn):
    sim = Simulator(dut)
    sim.add_process(_clock(dut))
    sim.add_testbench(bench_fn)
    sim.run()


def _frames(rng, n):
    return [rng.integers(0, 256, (FH, FW, 3)).astype(np.uint8) for _ in range(n)]


async def _stream(ctx, b, beats, *, idle, stall, soft_p, cmd_p):
    """Offer ``beats`` with random idle clocks and back-pressure, writing
    COMMAND (soft reset, or a patch capture) at random clocks; then drain."""
    d, rng = b.dut, b.rng
    i, offered, ready_low, axi = 0, False, False, False
    quiet = 0
    while i < len(beats) or quiet < 200:
        # m_axis_video back-pressure in bursts, so that resets meet long stalls
        if rng.random() < 0.15:
            ready_low = rng.random() < stall
        ctx.set(d.m_axis_video_tready, int(not ready_low or i >= len(beats)))
        if not offered and i < len(beats) and rng.random() >= idle:
            wd, u, last = beats[i]
            for n, v in zip(("tvalid",) + PAYLOAD, (1, wd, u, last)):
                ctx.set(getattr(d, f"s_axis_video_{n}"), v)
            offered = True
        if not axi and rng.random() < soft_p:
            b.axi_write(ctx, "COMMAND", soft_reset=1)
            axi = True
        elif not axi and rng.random() < cmd_p:
            b.axi_write(ctx, "COMMAND", capture_patch=1, start_at_init=1)
            axi = True
        took = await b.tick(ctx) and offered
        if axi:
            axi = b.axi_step(ctx)
        if took:
            i, offered = i + 1, False
            ctx.set(d.s_axis_video_tvalid, 0)
        quiet = quiet + 1 if i >= len(beats) and not axi else 0


def _check_big(b):
    """After every soft reset the big stream starts with ``first``; a capture
    not cut by a soft reset is a whole raster rectangle from ``first`` to
    ``last``."""
    resets = iter(b.soft_at + [None])
    nxt = next(resets)
    cur, clean = None, False       # pixels of the capture running; since a first
    whole = 0
    for cyc, p in b.big:
        while nxt is not None and cyc > nxt:
            cur, clean, nxt = None, False, next(resets)
        if p["first"]:
            cur, clean = [], True
        assert clean, f"big pixel at clock {cyc} after a soft reset without a first"
        cur.append((p["row"], p["col"]))
        if p["last"]:
            rows = sorted({r for r, _ in cur})
            cols = sorted({c for _, c in cur})
            assert cur == [(r, c) for r in rows for c in cols], "capture not a raster rectangle"
            assert rows == list(range(rows[0], rows[-1] + 1))
            assert cols == list(range(cols[0], cols[-1] + 1))
            whole += 1
            cur, clean = None, False
    return whole


def test_soft_reset_keeps_the_video(rng):
    """Soft resets at random clocks on a flowing, back-pressured stream: no
    beat lost, changed, reordered or duplicated; both ports obey the
    handshake; captures restart cleanly."""
    dut = MosseTracker(P, max_width=FW, max_height=FH)
    beats = flatten_lines([ln for f in _frames(rng, 6) for ln in frame_lines(f)])
    b = Bench(dut, rng)

    async def bench(ctx):
        await b.start(ctx)
        await b.write(ctx, "INIT_POS", x=30, y=20)
        await _stream(ctx, b, beats, idle=0.2, stall=0.5, soft_p=0.0025, cmd_p=0.02)

    _run(dut, bench)
    assert len(b.soft_at) >= 8, "too few soft resets to mean anything"
    assert b.soft_stalled >= 2, "no soft reset while m_axis_video was stalled"
    got = b.m_chk.transfers
    assert b.s_chk.transfers == beats
    assert len(got) == len(beats), f"{len(beats) - len(got)} beats lost"
    assert got == beats, "video changed or reordered"
    assert _check_big(b) >= 1, "no whole capture exercised"


def test_soft_reset_while_stalled(rng):
    """A soft reset in every clock of a long ``m_axis_video_tready``-low
    stretch with the whole path full, then the stream drains unchanged."""
    dut = MosseTracker(P, max_width=FW, max_height=FH)
    beats = flatten_lines(frame_lines(_frames(rng, 1)[0]))
    b = Bench(dut, rng)

    async def bench(ctx):
        await b.start(ctx)
        await _stream(ctx, b, beats[:40], idle=0.0, stall=0.0, soft_p=0.0, cmd_p=0.0)
        ctx.set(dut.m_axis_video_tready, 0)
        # fill the output register, the skid entry and stages A to C; the
        # next beat stays offered (and refused) across the soft resets
        i = 40
        wd, u, last = beats[i]
        for n, v in zip(("tvalid",) + PAYLOAD, (1, wd, u, last)):
            ctx.set(getattr(dut, f"s_axis_video_{n}"), v)
        for _ in range(10):
            if await b.tick(ctx):
                i += 1
                wd, u, last = beats[i]
                for n, v in zip(PAYLOAD, (wd, u, last)):
                    ctx.set(getattr(dut, f"s_axis_video_{n}"), v)
        assert i > 43, "the path should hold a few beats"
        for _ in range(4):
            await b.write(ctx, "COMMAND", soft_reset=1)
        taken = [await b.tick(ctx) for _ in range(3)]
        assert not any(taken), "a beat was taken with the output stalled"
        ctx.set(dut.s_axis_video_tvalid, 0)
        await _stream(ctx, b, beats[i:], idle=0.1, stall=0.3, soft_p=0.02, cmd_p=0.0)

    _run(dut, bench)
    assert b.soft_stalled >= 4
    assert b.m_chk.transfers == beats


def test_box_across_soft_reset(rng):
    """The box: a frame under way at the soft reset keeps its box (latched
    at its start of frame) to its end; later frames have none until
    ``COMMAND.start_at_init`` loads a position again, from the next start of
    frame on."""
    dut = MosseTracker(P, max_width=FW, max_height=FH)
    frames = _frames(rng, 5)
    box = dict(x=30, y=20, w=16, h=12, thickness=1)
    colour = (255, 255, 0)      # BOX_COLOUR's reset value
    b = Bench(dut, rng)
    nb = FW // 4 * FH

    async def frame(ctx, f, at=None, **cmd):
        beats = flatten_lines(frame_lines(f))
        if at is None:
            await _stream(ctx, b, beats, idle=0.1, stall=0.2, soft_p=0.0, cmd_p=0.0)
            return
        await _stream(ctx, b, beats[:at], idle=0.1, stall=0.2, soft_p=0.0, cmd_p=0.0)
        await b.write(ctx, "COMMAND", **cmd)
        await _stream(ctx, b, beats[at:], idle=0.1, stall=0.2, soft_p=0.0, cmd_p=0.0)

    async def bench(ctx):
        await b.start(ctx)
        await b.write(ctx, "INIT_POS", x=box["x"], y=box["y"])
        await b.write(ctx, "BOX_SIZE", w=box["w"], h=box["h"], thickness=box["thickness"])
        await b.write(ctx, "COMMAND", start_at_init=1)
        await b.write(ctx, "CONTROL", box_en=1)
        await frame(ctx, frames[0])                              # box
        await frame(ctx, frames[1], at=nb // 2, soft_reset=1)    # box to its end
        await frame(ctx, frames[2], at=nb // 3, start_at_init=1)  # none
        await frame(ctx, frames[3])                              # box again
        await frame(ctx, frames[4])                              # box

    _run(dut, bench)
    words = [t[0] for t in b.m_chk.transfers]
    assert len(words) == 5 * nb
    got = [beats_to_frame([words[k * nb + y * (FW // 4):k * nb + (y + 1) * (FW // 4)]
                           for y in range(FH)]) for k in range(5)]
    boxed = [draw_box(f, box["x"], box["y"], box["w"], box["h"], box["thickness"] + 1, colour)
             for f in frames]
    want = [boxed[0], boxed[1], frames[2], boxed[3], boxed[4]]
    for k, (g, w) in enumerate(zip(got, want)):
        assert np.array_equal(g, w), f"frame {k}"
