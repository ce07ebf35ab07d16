# SPDX-License-Identifier: BSD-2-Clause
"""Window read-back from the 4-bank big-window buffer, against
extract_window (z = ONE) and rtl.scale_model.scaled_window (any z)."""

import numpy as np
import pytest
from amaranth import Module
from amaranth.lib.memory import Memory
from amaranth.sim import Simulator

from rtl.scale_model import axis, big_bounds, one, scaled_window
from rtl.spec.params import FixedParams
from rtl.stream.window_model import extract_window
from rtl.window_reader import N_BANKS, WindowReader

P = FixedParams(win_w=16, win_h=8, psr_exclude=5)


def big_buffer(grey, px, py, p):
    """What the capture leaves in the buffer: in-frame pixels of the big
    window, 0xEE (never read) elsewhere."""
    fh, fw = grey.shape
    buf = np.full((p.big_h, p.big_w), 0xEE, p.grey.dtype)
    bx, by = px - p.win_w, py - p.win_h
    for r in range(p.big_h):
        for c in range(p.big_w):
            y, x = by + r, bx + c
            if 0 <= x < fw and 0 <= y < fh:
                buf[r, c] = grey[y, x]
    return buf, bx, by


def bank_contents(buf):
    """Bank ``(r & 1) << 1 | (c & 1)`` holds ``buf[r, c]`` at
    ``Cat(c >> 1, r >> 1)``."""
    return [buf[b >> 1::2, b & 1::2].reshape(-1) for b in range(N_BANKS)]


def run(p, buf, reads, rng, ready_p=0.7, back_to_back=False):
    """Simulate ``reads`` (dicts of the start inputs) one after the other.

    Returns, per read, ``(grey, first, last, cycles)`` arrays (``cycles``:
    clocks from the read's start to each pixel's transfer), in raster order.
    With ``back_to_back`` each read starts as soon as ``busy`` falls, else
    after the previous read's last pixel.
    """
    dut = WindowReader(p)
    top = Module()
    top.submodules.dut = dut
    for b, data in enumerate(bank_contents(buf)):
        mem = Memory(shape=p.grey_bits, depth=len(data), init=[int(v) for v in data])
        top.submodules[f"bank{b}"] = mem
        rp = mem.read_port()
        top.d.comb += [rp.addr.eq(getattr(dut, f"mem_addr{b}")), rp.en.eq(dut.mem_en),
                       getattr(dut, f"mem_data{b}").eq(rp.data)]
    sizes = [(p.patch_w * p.patch_h) if r.get("patch") else p.n_pixels for r in reads]
    total = sum(sizes)
    out, starts = [], []

    async def bench(ctx):
        pending = list(reads)
        cyc = 0
        while len(out) < total:
            go = bool(pending) and not ctx.get(dut.busy) and (
                back_to_back or len(out) == sum(sizes[:len(starts)]))
            if go:
                r = pending.pop(0)
                for name in ("cx", "cy", "z", "bx", "by", "fw", "fh", "patch"):
                    ctx.set(getattr(dut, name), int(r.get(name, 0)))
                starts.append(cyc)
            ctx.set(dut.start, int(go))
            ctx.set(dut.o.ready, int(rng.random() < ready_p))
            _, _, v, rdy, pl = await ctx.tick().sample(dut.o.valid, dut.o.ready, dut.o.payload)
            if v and rdy:
                out.append((pl.grey, pl.first, pl.last, cyc))
            cyc += 1
            assert cyc < 20 * total + 100, "reader stalled (a pixel dropped?)"

    sim = Simulator(top)
    sim.add_clock(1e-8)
    sim.add_testbench(bench)
    sim.run()
    res, k = [], 0
    for n, s in zip(sizes, starts):
        a = np.array(out[k:k + n])
        res.append((a[:, 0], a[:, 1], a[:, 2], a[:, 3] - s))
        k += n
    return res


def check_tags(first, last):
    n = len(first)
    assert list(first) == [int(k == 0) for k in range(n)]
    assert list(last) == [int(k == n - 1) for k in range(n)]


@pytest.mark.parametrize("pos,grey_bits", [((40, 20), 8), ((0, 0), 8), ((59, 29), 8),
                                           ((3, 28), 8), ((30, 1), 8), ((40, 20), 10),
                                           ((59, 1), 10)])
def test_windows_and_patch(pos, grey_bits, rng):
    """At z = ONE: the unscaled window of the frame, and the patch."""
    fh, fw = 30, 60
    p = P.replace(grey_bits=grey_bits)
    grey = rng.integers(0, p.grey.max + 1, (fh, fw)).astype(p.grey.dtype)
    px, py = pos
    buf, bx, by = big_buffer(grey, px, py, p)
    # the tracking window, update windows displaced by up to half a window,
    # and the patch
    reads = [(px, py, False), (px - 8, py + 3, False), (px + 7, py - 4, False), (px, py, True)]
    got = run(p, buf, [dict(cx=cx, cy=cy, z=one(p), bx=bx, by=by, fw=fw, fh=fh, patch=pt)
                       for cx, cy, pt in reads], rng)
    for (cx, cy, patch), (g, first, last, _) in zip(reads, got):
        w, h = (p.patch_w, p.patch_h) if patch else (p.win_w, p.win_h)
        np.testing.assert_array_equal(g.reshape(h, w), extract_window(grey, cx, cy, w, h))
        check_tags(first, last)


def scaled_case(p, rng, n_reads):
    """A random frame size, a big window captured at a centre that is often
    near an edge, random big-window contents, and reads of windows (and a
    patch) displaced by up to half a window (often all of it, so that
    scales above ONE reach past the big window) at random scales."""
    fw, fh = int(rng.integers(8, 90)), int(rng.integers(6, 60))

    def edge_biased(n):
        return int(rng.choice([0, 1, n - 2, n - 1, int(rng.integers(0, n))]))

    def offset(half):
        return int(rng.choice([-half, half, int(rng.integers(-half, half + 1))]))

    cap_cx, cap_cy = edge_biased(fw), edge_biased(fh)
    big = rng.integers(0, p.grey.max + 1, (p.big_h, p.big_w)).astype(p.grey.dtype)
    o = one(p)
    reads = []
    for k in range(n_reads):
        z = int(rng.choice([rng.integers(o // 4, o * 103 // 100 + 1),
                            rng.integers(o, o * 103 // 100 + 1)]))
        reads.append(dict(cx=cap_cx + offset(p.win_w // 2), cy=cap_cy + offset(p.win_h // 2),
                          z=z, bx=cap_cx - p.win_w, by=cap_cy - p.win_h, fw=fw, fh=fh,
                          patch=int(k == n_reads - 1)))
    return big, cap_cx, cap_cy, reads


def want_scaled(p, big, cap_cx, cap_cy, r):
    w, h = (p.patch_w, p.patch_h) if r["patch"] else (p.win_w, p.win_h)
    bx, by = cap_cx - p.win_w, cap_cy - p.win_h

    def cells(ys, xs):
        return big[np.ix_((ys - by) % p.big_h, (xs - bx) % p.big_w)]

    bounds = big_bounds(cap_cx, cap_cy, r["fw"], r["fh"], p)
    return scaled_window(cells, r["cx"], r["cy"], r["z"], w, h, bounds, p), bounds, (w, h)


def clamps(p, r, bounds, wh):
    """Which clamps bind: ``"frame"`` (a cell outside the frame), ``"x lo"``
    ... ``"y hi"`` (a cell of the frame outside the big window)."""
    lx, hx, ly, hy = bounds
    out = set()
    for ax, c, n, lo, hi, f in (("x", r["cx"], wh[0], lx, hx, r["fw"]),
                                ("y", r["cy"], wh[1], ly, hy, r["fh"])):
        a, b, _ = axis(c, r["z"], n, -10 ** 9, 10 ** 9, p)
        if (a < 0).any() or (b > f - 1).any():
            out.add("frame")
        if ((a >= 0) & (a < lo)).any():
            out.add(f"{ax} lo")
        if ((b <= f - 1) & (b > hi)).any():
            out.add(f"{ax} hi")
    return out


def test_scaled_random(rng):
    """Random scales in [ONE/4, 1.03 ONE], edges, back-pressure, tags."""
    seen = set()
    for case in range(10):
        big, cap_cx, cap_cy, reads = scaled_case(P, rng, 4)
        ready_p = float(rng.choice([1.0, 0.7, 0.3]))
        got = run(P, big, reads, rng, ready_p=ready_p, back_to_back=bool(case % 2))
        for r, (g, first, last, _) in zip(reads, got):
            want, bounds, (w, h) = want_scaled(P, big, cap_cx, cap_cy, r)
            np.testing.assert_array_equal(g.reshape(h, w), want,
                                          err_msg=f"case {case}, read {r}, cap {cap_cx, cap_cy}")
            check_tags(first, last)
            seen |= clamps(P, r, bounds, (w, h))
    assert seen == {"frame", "x lo", "x hi", "y lo", "y hi"}, f"clamps exercised: {seen}"


@pytest.mark.parametrize("fw,fh,cap", [(40, 20, (35, 3)), (200, 100, (100, 50))])
def test_scale_extremes(fw, fh, cap, rng):
    """The narrowest and widest z the port takes, near the frame's edge (the
    frame's clamp binds) and inside a large frame (the big window's)."""
    o = one(P)
    big = rng.integers(0, P.grey.max + 1, (P.big_h, P.big_w)).astype(P.grey.dtype)
    reads = [dict(cx=cap[0] + dx, cy=cap[1] + dy, z=z, bx=cap[0] - P.win_w, by=cap[1] - P.win_h,
                  fw=fw, fh=fh, patch=pt)
             for dx, dy, z, pt in ((0, 0, 1, 0), (-8, 4, 4 * o - 1, 0), (8, -4, 2 * o + 7, 1),
                                   (3, 1, o // 4, 1))]
    seen = set()
    for r, (g, first, last, _) in zip(reads, run(P, big, reads, rng)):
        want, bounds, (w, h) = want_scaled(P, big, *cap, r)
        np.testing.assert_array_equal(g.reshape(h, w), want, err_msg=str(r))
        check_tags(first, last)
        seen |= clamps(P, r, bounds, (w, h))
    assert seen >= ({"frame"} if fw == 40 else {"x lo", "x hi", "y lo", "y hi"})


def test_default_size(rng):
    """The 64 x 64 build: a scaled window and the unscaled one."""
    p = FixedParams()
    big = rng.integers(0, p.grey.max + 1, (p.big_h, p.big_w)).astype(p.grey.dtype)
    fw, fh = 300, 200
    cap_cx, cap_cy = 290, 40
    reads = [dict(cx=cap_cx - 20, cy=cap_cy + 12, z=int(one(p) * 0.83), bx=cap_cx - p.win_w,
                  by=cap_cy - p.win_h, fw=fw, fh=fh, patch=0),
             dict(cx=cap_cx + 5, cy=cap_cy - 30, z=one(p), bx=cap_cx - p.win_w,
                  by=cap_cy - p.win_h, fw=fw, fh=fh, patch=0)]
    for r, (g, first, last, _) in zip(reads, run(p, big, reads, rng, ready_p=0.8,
                                                 back_to_back=True)):
        want, _, _ = want_scaled(p, big, cap_cx, cap_cy, r)
        np.testing.assert_array_equal(g.reshape(p.win_h, p.win_w), want, err_msg=str(r))
        check_tags(first, last)


def test_full_rate_and_latency(rng):
    """With o.ready high: the first pixel ``latency`` clocks after start,
    then one a clock."""
    big = rng.integers(0, P.grey.max + 1, (P.big_h, P.big_w)).astype(P.grey.dtype)
    r = dict(cx=20, cy=10, z=one(P) * 3 // 4, bx=20 - P.win_w, by=10 - P.win_h, fw=64, fh=32)
    lat = WindowReader(P).latency
    for res in run(P, big, [r, dict(r, patch=1)], rng, ready_p=1.0, back_to_back=True):
        cycles = res[3]
        assert list(cycles) == list(range(lat, lat + len(cycles)))


def test_params_checked():
    with pytest.raises(TypeError):
        WindowReader({"win_w": 16})
    assert WindowReader().params == FixedParams()
