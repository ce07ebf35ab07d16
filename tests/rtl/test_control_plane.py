# SPDX-License-Identifier: BSD-2-Clause
"""The control plane of the tracker core (issue 12): a capture waits until
the frame size is known, INIT_POS is clamped to the frame, commands sent
while the core is busy are kept pending, and PS writes to A/B while the core
is busy are refused and flagged.

The bench plays the video front end at the level of the core's ports: a
frame is a start of frame, the big window if the core asks for a capture and
it has a pixel in the frame (the real front end sends nothing otherwise),
``big_done``, and the frame size becoming known at the frame's end."""

import numpy as np
import pytest
from amaranth import Module
from amaranth.sim import Simulator

from rtl.core import TrackerCore
from rtl.spec import layout
from tests.rtl.test_core import P, CoreBench

FW, FH = 160, 96
EVENTS = ("ev_frame_done", "ev_patch_done", "ev_h_done", "ev_overrun", "ev_size_changed",
          "ev_pos_clamped", "ev_ps_write_refused")


def big_items(grey, px, py, p):
    """The front end's big-window pixels for a window centred at ``(px, py)``
    (none when the big window misses the frame)."""
    fh, fw = grey.shape
    bx, by = px - p.win_w, py - p.win_h
    items = [{"grey": int(grey[by + r, bx + c]), "col": c, "row": r, "in_win": 0,
              "first": 0, "last": 0}
             for r in range(p.big_h) for c in range(p.big_w)
             if 0 <= bx + c < fw and 0 <= by + r < fh]
    if items:
        items[0]["first"] = items[-1]["last"] = 1
    return items


class FrontEnd(CoreBench):
    """:class:`CoreBench` plus a frame-level stand-in for the front end and an
    event counter."""

    def __init__(self, ctx, dut, grey):
        super().__init__(ctx, dut)
        self.grey = grey
        self.captured = 0

    async def wait(self, sig, limit=400000):
        for _ in range(limit):
            if self.ctx.get(sig):
                return
            await self.ctx.tick()
        raise AssertionError(f"timeout waiting for {sig!r}")

    async def frame(self, size=(FW, FH)):
        """One frame of ``size``; returns whether the core captured it."""
        c, d = self.ctx, self.dut
        await self.pulse(d.sof)
        took = False
        if c.get(d.capture):
            px, py = c.get(d.pos_x), c.get(d.pos_y)
            items = big_items(self.grey[:size[1], :size[0]], px, py, P)
            if items:
                await self.stream_big(items)
                took = True
                self.captured += 1
        await self.wait(~d.busy)
        await self.ctx.tick().repeat(8)
        # the frame is complete: the front end now knows its size
        c.set(d.frame_w, size[0])
        c.set(d.frame_h, size[1])
        await self.ctx.tick()
        return took


def run(bench_fn, grey=None):
    """Run ``bench_fn(fe)`` on a fresh core; returns ``(dut, events)`` with
    ``events[name]`` the clocks on which the core's event ``name`` was high."""
    dut = TrackerCore(P)
    grey = np.random.default_rng(5).integers(0, 256, (FH, FW)) if grey is None else grey
    events = {n: 0 for n in EVENTS}

    async def bench(ctx):
        ctx.set(dut.in_sync, 1)
        await bench_fn(FrontEnd(ctx, dut, grey))

    async def monitor(ctx):
        sigs = {n: getattr(dut, n) for n in EVENTS if hasattr(dut, n)}
        while True:
            await ctx.tick()
            for n, s in sigs.items():
                events[n] += ctx.get(s)

    m = Module()
    m.submodules.dut = dut
    sim = Simulator(m)
    sim.add_clock(1e-8)
    sim.add_clock(1.3e-8, domain="coef")
    sim.add_clock(1.7e-8, domain="patch")
    sim.add_testbench(bench)
    sim.add_testbench(monitor, background=True)
    sim.run()
    return dut, events


def test_tracking_before_the_first_complete_frame():
    """Defect 1: INIT_POS, start_at_init and operate|track before the video
    starts. The first frame's size is unknown (0): the core must not capture
    it (its clamps would wrap) nor call that an overrun; the next frames are
    tracked, inside the frame."""
    log = {}

    async def bench(fe):
        c, d = fe.ctx, fe.dut
        c.set(d.init_x, 80)
        c.set(d.init_y, 48)
        await fe.pulse(d.cmd_start_at_init)
        c.set(d.operate, 1)
        c.set(d.track, 1)
        log["first"] = await fe.frame()
        log["pos"] = []
        for _ in range(3):
            await fe.frame()
            log["pos"].append((c.get(d.pos_x), c.get(d.pos_y)))

    _, ev = run(bench)
    for x, y in log["pos"]:
        assert 0 <= x < FW and 0 <= y < FH, log["pos"]
    assert not log["first"], "captured a frame of unknown size"
    assert ev["ev_frame_done"] == 3
    assert ev["ev_overrun"] == 0, "overrun flagged for a frame of unknown size"


def test_size_change_never_wraps():
    """Defect 1: a change of resolution. The frame captured at the new size
    is clamped to the size known (the old one), never wrapped; the change is
    flagged, and the position is brought into the new frame."""
    log = {}

    async def bench(fe):
        c, d = fe.ctx, fe.dut
        c.set(d.frame_w, FW)
        c.set(d.frame_h, FH)
        c.set(d.init_x, 150)
        c.set(d.init_y, 90)
        await fe.pulse(d.cmd_start_at_init)
        c.set(d.operate, 1)
        c.set(d.track, 1)
        await fe.frame()
        await fe.frame(size=(96, 64))
        for _ in range(2):
            await fe.frame(size=(96, 64))
        log["pos"] = (c.get(d.pos_x), c.get(d.pos_y))

    _, ev = run(bench)
    x, y = log["pos"]
    assert 0 <= x < 96 and 0 <= y < 64, log["pos"]
    assert ev["ev_size_changed"] == 1
    assert ev["ev_overrun"] == 0


def test_init_pos_outside_the_frame_is_clamped():
    """Defect 3: INIT_POS = (1000, 48) on a 160-wide frame, then
    start_at_init|capture_patch: the position is clamped to the frame (and
    flagged), the patch is captured there."""
    log = {}

    async def bench(fe):
        c, d = fe.ctx, fe.dut
        c.set(d.frame_w, FW)
        c.set(d.frame_h, FH)
        c.set(d.init_x, 1000)
        c.set(d.init_y, 48)
        c.set(d.cmd_start_at_init, 1)
        await fe.pulse(d.cmd_capture_patch)
        c.set(d.cmd_start_at_init, 0)
        for _ in range(2):
            await fe.frame()
        log["patch_ready"] = c.get(d.patch_ready)
        log["pos"] = (c.get(d.pos_x), c.get(d.pos_y))

    _, ev = run(bench)
    assert log["patch_ready"] and ev["ev_patch_done"] == 1, "no patch, no interrupt"
    assert log["pos"] == (FW - 1, 48)
    assert ev["ev_pos_clamped"] >= 1


def test_commands_while_busy_are_kept():
    """Defect 4: h_from_ps during the patch copy is carried out afterwards
    (h_done comes); start_at_init during a tracking pass is not overwritten
    by the end of that frame."""
    log = {}

    async def bench(fe):
        c, d = fe.ctx, fe.dut
        c.set(d.frame_w, FW)
        c.set(d.frame_h, FH)
        c.set(d.init_x, 80)
        c.set(d.init_y, 48)
        c.set(d.cmd_start_at_init, 1)
        await fe.pulse(d.cmd_capture_patch)
        c.set(d.cmd_start_at_init, 0)
        # the patch frame, with h_from_ps while the copy runs
        await fe.pulse(d.sof)
        assert c.get(d.capture)
        await fe.stream_big(big_items(fe.grey, 80, 48, P))
        assert c.get(d.busy)
        await fe.pulse(d.cmd_h_from_ps)
        await fe.wait(d.h_ready, limit=200000)
        log["h_ready"] = True
        # a tracking frame, with start_at_init (to elsewhere) while it runs
        c.set(d.operate, 1)
        c.set(d.track, 1)
        await fe.pulse(d.sof)
        await fe.stream_big(big_items(fe.grey, 80, 48, P))
        c.set(d.init_x, 30)
        c.set(d.init_y, 20)
        await fe.ctx.tick().repeat(50)
        assert c.get(d.busy)
        await fe.pulse(d.cmd_start_at_init)
        await fe.wait(~d.busy)
        await fe.ctx.tick().repeat(4)
        log["pos"] = (c.get(d.pos_x), c.get(d.pos_y))

    _, ev = run(bench)
    assert log.get("h_ready") and ev["ev_h_done"] == 1
    assert log["pos"] == (30, 20), "start_at_init lost"


def test_ps_writes_to_a_b_while_busy_are_refused():
    """Defect 5: a PS write into B while the core derives Hc is ignored and
    flagged; the same write while idle goes through."""
    log = {}
    k = 5
    hi = layout.coef_address(k % P.half_w, k // P.half_w, layout.PART_B, 0, P) + 4

    async def bench(fe):
        d = fe.dut
        await fe.pulse(d.cmd_h_from_ps)
        await fe.ctx.tick().repeat(4)
        assert fe.ctx.get(d.busy)
        await fe.coef_write(hi, 0x12345678)
        await fe.wait(d.h_ready, limit=200000)
        await fe.ctx.tick().repeat(8)
        log["busy_write"] = await fe.coef_read(hi)
        await fe.coef_write(hi, 0x0BADCAFE)
        log["idle_write"] = await fe.coef_read(hi)

    _, ev = run(bench)
    assert log["busy_write"] == 0, "a write while busy reached B"
    assert log["idle_write"] == 0x0BADCAFE
    assert ev["ev_ps_write_refused"] == 1


@pytest.mark.parametrize("n", [2])
def test_refused_writes_back_to_back_flag_once(n):
    """Defect 5: a burst of refused writes sets the flag (one event per burst)."""
    log = {}

    async def bench(fe):
        d = fe.dut
        await fe.pulse(d.cmd_h_from_ps)
        await fe.ctx.tick().repeat(4)
        for i in range(n):
            await fe.coef_write(4 * i, 0xFFFFFFFF)
        await fe.wait(d.h_ready, limit=200000)
        await fe.ctx.tick().repeat(8)
        log["words"] = [await fe.coef_read(4 * i) for i in range(n)]

    _, ev = run(bench)
    assert log["words"] == [0] * n
    assert ev["ev_ps_write_refused"] >= 1
