# SPDX-License-Identifier: BSD-2-Clause
"""Tracker core in the Amaranth simulator over several frame steps, every
result bit-exact against the system model (FixedTracker): the filter
derived from A/B written through the PS port, position, peak, PSR, A, B and
Hc after each step, the patch, the PSR gate on and off."""

import numpy as np
import pytest
from amaranth import Module
from amaranth.sim import Simulator

from rtl.core import TrackerCore
from rtl.stream.frontend import WIN_SEEN_DELAY
from rtl.spec.params import FixedParams
from rtl.stream.decim_model import decimate
from rtl.stream.grey_model import grey_model
from sim.model import FixedTracker
from sim.scenes import Scene, SceneConfig
from rtl.spec import layout
from sw_ps.init import InitConfig

P = FixedParams(win_w=16, win_h=16, psr_exclude=5)


def big_items(grey, px, py, p, k=0):
    """The front end's big-window stream: in-frame pixels (at step ``2**k``
    the whole cells, rtl/stream/decim_model.py), raster order."""
    grey = decimate(grey, k)
    px, py = px >> k, py >> k
    fh, fw = grey.shape
    bx, by = px - p.win_w, py - p.win_h
    items = []
    for r in range(p.big_h):
        for c in range(p.big_w):
            y, x = by + r, bx + c
            if 0 <= x < fw and 0 <= y < fh:
                items.append({"grey": int(grey[y, x]), "col": c, "row": r, "in_win": 0,
                              "first": 0, "last": 0})
    items[0]["first"] = 1
    items[-1]["last"] = 1
    return items


class CoreBench:
    def __init__(self, ctx, dut):
        self.ctx, self.dut = ctx, dut

    async def pulse(self, sig):
        self.ctx.set(sig, 1)
        await self.ctx.tick()
        self.ctx.set(sig, 0)

    async def coef_write(self, addr, word):
        c, d = self.ctx, self.dut
        c.set(d.bram_coef.addr, addr)
        c.set(d.bram_coef.din, word)
        c.set(d.bram_coef.we, 0xF)
        c.set(d.bram_coef.en, 1)
        await c.tick("coef")
        c.set(d.bram_coef.en, 0)
        c.set(d.bram_coef.we, 0)

    async def coef_read(self, addr):
        c, d = self.ctx, self.dut
        c.set(d.bram_coef.addr, addr)
        c.set(d.bram_coef.en, 1)
        await c.tick("coef")
        c.set(d.bram_coef.en, 0)
        await c.tick("coef")
        return c.get(d.bram_coef.dout)

    async def patch_read(self, addr):
        c, d = self.ctx, self.dut
        c.set(d.bram_patch.addr, addr)
        c.set(d.bram_patch.en, 1)
        await c.tick("patch")
        c.set(d.bram_patch.en, 0)
        await c.tick("patch")
        return c.get(d.bram_patch.dout)

    async def wait(self, sig, limit=400000):
        for _ in range(limit):
            if self.ctx.get(sig):
                return
            await self.ctx.tick()
        raise AssertionError(f"timeout waiting for {sig}")

    async def stream_big(self, items, win_last=None):
        """The big window's cells, then ``big_done``; ``win_seen`` is raised
        with item ``win_last`` (the tracking window's last cell). Returns the
        clocks since that one."""
        c, d = self.ctx, self.dut
        await self.pulse(d.sof)
        since = None
        for i, it in enumerate(items):
            c.set(d.big.valid, 1)
            c.set(d.big.payload, it)
            c.set(d.win_seen, int(i == win_last))
            await c.tick()
            since = 1 if i == win_last else (None if since is None else since + 1)
        c.set(d.big.valid, 0)
        c.set(d.win_seen, 0)
        # the tracking passes start once their rows are in, before big_done
        self.early = bool(c.get(d.busy))
        await self.pulse(d.big_done)
        return None if since is None else since + 1

    async def wait_counting(self, sig, since, limit=400000):
        """:meth:`wait`, returning ``since`` plus the clocks waited."""
        for n in range(limit):
            if self.ctx.get(sig):
                return since + n
            await self.ctx.tick()
        raise AssertionError(f"timeout waiting for {sig}")

    async def wait_watching(self, sig, watch, limit=400000):
        """:meth:`wait` for ``sig``: ``(clocks waited, whether watch was high
        in any of them)``."""
        seen = False
        for n in range(limit):
            if self.ctx.get(sig):
                return n, seen
            seen |= bool(self.ctx.get(watch))
            await self.ctx.tick()
        raise AssertionError(f"timeout waiting for {sig}")

    async def read_coefs(self, p):

        async def rd(a):
            return await self.coef_read(a)
        return await _read_parts(rd, p)


async def _read_parts(rd, p):
    out = {}
    for part in (layout.PART_A_RE, layout.PART_A_IM, layout.PART_B, layout.PART_H_RE,
                 layout.PART_H_IM):
        arr = np.empty((p.win_h, p.half_w), dtype=object)
        for v in range(p.win_h):
            for u in range(p.half_w):
                base = layout.coef_address(u, v, part, 0, p)
                val = (await rd(base)) | ((await rd(base + 4)) << 32)
                arr[v, u] = val - (1 << 64) if val >> 63 else val
        out[part] = arr
    return out


def same(a, b):
    return [int(x) for x in np.asarray(a).flat] == [int(x) for x in np.asarray(b).flat]


#: (PSR gate, grey bits, sampling step, coast, SCALE.step): coasting from
#: frame COAST_FROM on
CASES = [(0.0, 8, 0, False, 0), (1000.0, 8, 0, False, 0), (0.0, 10, 2, False, 0),
         (0.0, 8, 1, True, 0), (0.0, 8, 1, False, 60)]
COAST_FROM = 3


@pytest.mark.parametrize("gate,grey_bits,decim,coast,scale", CASES)
def test_core_steps_against_model(gate, grey_bits, decim, coast, scale):
    """Every step bit-exact; at steps 2 and 4 (cells of 2x2 and 4x4 pixels)
    the positions stay full-resolution; with ``coast`` the threshold rises
    above any PSR at frame COAST_FROM, and from then the window moves at
    the velocity the earlier frames built up; with ``scale`` three scales
    run a frame (a large step and no margin, so that the scale, SIZE and
    the sampling step move in a few frames)."""
    n = COAST_FROM + 2 if coast else (6 if scale else 4)
    size = 10 << decim
    scene = Scene(SceneConfig(name="core", width=160 << decim, height=96 << decim, frames=n,
                              target_size=size, max_speed=2.0 * (1 << decim), seed=3,
                              attributes=("turbidity",), strength=0.5))
    frames = [scene.frame(k) for k in range(len(scene))]
    fw, fh = 160 << decim, 96 << decim
    p = P.replace(grey_bits=grey_bits)
    model = FixedTracker(p, psr_threshold=gate, init_config=InitConfig(n_samples=4),
                         scale_step=scale)
    model.init(frames[0], scene.box(0), decim=decim)
    x0, y0 = model.pos
    dut = TrackerCore(p)
    log = {"steps": []}

    def grey(frame):
        return grey_model(frame, p.grey_weights, grey_bits)

    async def bench(ctx):
        b = CoreBench(ctx, dut)
        ctx.set(dut.frame_w, fw)
        ctx.set(dut.frame_h, fh)
        ctx.set(dut.in_sync, 1)
        ctx.set(dut.init_x, x0)
        ctx.set(dut.init_y, y0)
        ctx.set(dut.init_k, decim)
        ctx.set(dut.coast_rate, model.coast_rate)
        ctx.set(dut.psr_threshold, model.psr_threshold_q)
        ctx.set(dut.scale_step, model.scale_step)
        ctx.set(dut.scale_limit, model.scale_limit)
        ctx.set(dut.scale_margin, model.scale_margin_field)
        ctx.set(dut.box_w, model.box_size[0])
        ctx.set(dut.box_h, model.box_size[1])
        await b.pulse(dut.cmd_start_at_init)
        # PATCH TO PS
        await b.pulse(dut.cmd_capture_patch)
        assert ctx.get(dut.capture)
        await b.stream_big(big_items(grey(frames[0]), x0, y0, p, decim))
        await b.wait(dut.patch_ready)
        words = [await b.patch_read(4 * i) for i in range(layout.patch_word_count(p))]
        log["patch"] = layout.patch_from_words(lambda a: words[a // 4], p)
        # H FROM PS: the PS writes A and B, the PL derives Hc
        for addr, word in layout.coef_words(model.a_re, model.a_im, model.b, p):
            await b.coef_write(addr, word)
        await b.pulse(dut.cmd_h_from_ps)
        await b.wait(dut.h_ready)
        log["init"] = await b.read_coefs(p)
        # tracking
        ctx.set(dut.operate, 1)
        ctx.set(dut.track, 1)
        ctx.set(dut.update, 1)
        for k in range(1, len(frames)):
            assert ctx.get(dut.capture), k
            if coast and k == COAST_FROM:
                ctx.set(dut.coast_threshold, (1 << p.psr_width) - 1)
            px, py, pk = ctx.get(dut.pos_x), ctx.get(dut.pos_y), ctx.get(dut.pos_k)
            assert scale or pk == decim
            before = dict(k=pk, size=(ctx.get(dut.size_w), ctx.get(dut.size_h)))
            items = big_items(grey(frames[k]), px, py, p, pk)
            # the tracking window's last in-frame cell (the centre W x H of the big window)
            last = max(i for i, it in enumerate(items)
                       if p.win_h // 2 <= it["row"] < 3 * p.win_h // 2
                       and p.win_w // 2 <= it["col"] < 3 * p.win_w // 2)
            since = await b.stream_big(items, last)
            # the position is published, with its latency, before the update runs
            since = await b.wait_counting(dut.ev_position, since)
            await ctx.tick()
            published = dict(pos=(ctx.get(dut.pos_x), ctx.get(dut.pos_y)), k=ctx.get(dut.pos_k),
                             psr=ctx.get(dut.psr), size=(ctx.get(dut.size_w), ctx.get(dut.size_h)),
                             latency=ctx.get(dut.latency), since=since + WIN_SEEN_DELAY,
                             frame_done=ctx.get(dut.ev_frame_done))
            after, upd_ran = await b.wait_watching(dut.ev_frame_done, dut.upd.busy)
            await b.wait(~dut.busy)
            step = dict(published=published, before=before, publish_to_done=after,
                        upd_ran=upd_ran, early=b.early,
                        pos=(ctx.get(dut.pos_x), ctx.get(dut.pos_y)), peak=ctx.get(dut.peak),
                        psr=ctx.get(dut.psr), updated=ctx.get(dut.updated),
                        cycles=ctx.get(dut.cycles), coasting=ctx.get(dut.coasting),
                        velocity=(ctx.get(dut.vel_x), ctx.get(dut.vel_y)),
                        k=ctx.get(dut.pos_k), z=ctx.get(dut.scale_z), n=ctx.get(dut.scale_n),
                        size=(ctx.get(dut.size_w), ctx.get(dut.size_h)))
            step["coefs"] = await b.read_coefs(p)
            log["steps"].append(step)

    m = Module()
    m.submodules.dut = dut
    sim = Simulator(m)
    sim.add_clock(1e-8)
    sim.add_clock(1.3e-8, domain="coef")
    sim.add_clock(1.7e-8, domain="patch")
    sim.add_testbench(bench)
    sim.run()

    patch = model.patch(frames[0], x0, y0)
    np.testing.assert_array_equal(log["patch"], patch)
    if grey_bits > 8:
        assert np.any(patch % 4), "the 10-bit patch must hold values between 8-bit levels"
    init = log["init"]
    assert same(init[layout.PART_H_RE], model.h_re) and same(init[layout.PART_H_IM], model.h_im)
    assert same(init[layout.PART_B], model.b)
    updated_any = skipped_any = scaled_any = decim_moved = False
    for k, step in enumerate(log["steps"], start=1):
        if coast and k == COAST_FROM:
            model.coast_threshold_q = (1 << p.psr_width) - 1
        r = model.step(frames[k])
        assert step["pos"] == (r.cx, r.cy), (k, step["pos"], (r.cx, r.cy))
        assert step["coasting"] == r.coasting and step["velocity"] == r.velocity, k
        assert r.coasting == (coast and k >= COAST_FROM)
        assert step["peak"] == r.peak and step["psr"] == r.psr, k
        assert step["updated"] == r.updated, k
        pub = step["published"]
        # the position is final at its interrupt; the scale candidates run
        # after it, so the step and SIZE change only at the frame's end
        assert (pub["pos"], pub["psr"]) == (step["pos"], step["psr"]), (k, pub)
        assert (pub["k"], pub["size"]) == (step["before"]["k"], step["before"]["size"]), (k, pub)
        assert pub["latency"] == pub["since"], (k, pub)
        # an update runs between the position and the frame's end
        assert step["upd_ran"] == r.updated, (k, step)
        assert (step["k"], step["z"], step["n"], step["size"]) == (r.k, r.z, r.n, r.size), \
            (k, step["k"], step["z"], step["n"], step["size"], r.k, r.z, r.n, r.size)
        scaled_any |= r.n != 0
        decim_moved |= r.k != decim
        c = step["coefs"]
        assert same(c[layout.PART_A_RE], model.a_re) and same(c[layout.PART_A_IM], model.a_im)
        assert same(c[layout.PART_B], model.b), k
        assert same(c[layout.PART_H_RE], model.h_re) and same(c[layout.PART_H_IM], model.h_im)
        updated_any |= r.updated
        skipped_any |= not r.updated
    # gate off: the paper's update on every frame; a gate above any PSR (or
    # coasting): none
    assert updated_any == (gate == 0.0)
    assert skipped_any == (gate > 0.0 or coast)
    # the tracking passes started before the big window was whole
    assert any(st["early"] for st in log["steps"])
    # the scale search moved the scale and, across a cell size, the step
    assert scaled_any == bool(scale) and decim_moved == bool(scale)
    if coast:
        # the coasting frames moved by the velocity, which is not zero
        last = log["steps"][COAST_FROM - 2:]
        v = last[0]["velocity"]
        assert v != (0, 0)
        for a, b in zip(last, last[1:]):
            f = p.subpix_frac
            assert b["pos"] == tuple(c + ((vv + (1 << (f - 1))) >> f)
                                     for c, vv in zip(a["pos"], v)), "coast step"
