# SPDX-License-Identifier: BSD-2-Clause
"""Peak search, PSR and sub-pixel peak against rtl.peak_model, reading the
exclusion square through a model of the IFFT's auxiliary port; the parabola
vertex alone against subpixel_model, and subpixel_model against float64."""

from fractions import Fraction

import numpy as np
import pytest
from amaranth import Module
from amaranth.lib.memory import Memory
from amaranth.sim import Simulator

from rtl.spec.params import FixedParams
from rtl.peak import ParabolaVertex, PeakPsr, outputs_model
from rtl.peak_model import displacement, peak_model, psr_model, subpixel, subpixel_model
from rtl.seqdiv import SeqDivider

FIELDS = ("peak", "px", "py", "dx", "dy", "psr", "sub_x", "sub_y")


def stream_order(p, order):
    """The raster indices of the samples in the order PeakPsr takes them:
    raster, or column by column with each column's rows bit-reversed (the
    2-D FFT's ``cols_out``)."""
    n, h, w = p.n_pixels, p.win_h, p.win_w
    if order == "raster":
        return list(range(n))
    lh = (h - 1).bit_length()
    rev = [int(format(k, f"0{lh}b")[::-1], 2) for k in range(h)]
    return [rev[k % h] * w + k // h for k in range(n)]


def run(p, maps, order="raster"):
    """Each map through a fresh PeakPsr; returns one dict of the result ports
    a map, plus ``clocks`` (from the last sample's handshake to ``done``)."""
    results = []
    n = p.n_pixels
    for r in maps:
        m = Module()
        m.submodules.dut = dut = PeakPsr(p, order=order)
        mem = Memory(shape=2 * p.fft_width, depth=n,
                     init=[int(v) & ((1 << p.fft_width) - 1) for v in r.reshape(-1)])
        m.submodules.mem = mem
        rp = mem.read_port()
        m.d.comb += [rp.addr.eq(dut.aux_addr), rp.en.eq(dut.aux_en), dut.aux_data.eq(rp.data)]
        items = [{"re": int(r.flat[a]), "im": 7, "inverse": 1, "first": int(k == 0),
                  "last": int(k == n - 1)} for k, a in enumerate(stream_order(p, order))]
        got = {}

        async def bench(ctx, dut=dut, items=items, got=got):
            for it in items:
                ctx.set(dut.i.valid, 1)
                ctx.set(dut.i.payload, it)
                await ctx.tick().until(dut.i.ready)
            ctx.set(dut.i.valid, 0)
            clocks = 0
            while not ctx.get(dut.done):
                await ctx.tick()
                clocks += 1
            for f in FIELDS:
                got[f] = ctx.get(getattr(dut, f))
            got["clocks"] = clocks
            await ctx.tick()
            # done is a one-clock pulse; the results stay
            assert not ctx.get(dut.done)
            assert all(ctx.get(getattr(dut, f)) == got[f] for f in FIELDS)

        sim = Simulator(m)
        sim.add_clock(1e-8)
        sim.add_testbench(bench)
        sim.run()
        results.append(got)
    return results


def check(p, maps, order="raster"):
    """Run ``maps`` and compare every result port with the model."""
    outs = run(p, maps, order)
    for k, (r, got) in enumerate(zip(maps, outs)):
        want = outputs_model(r, p)
        assert {f: got[f] for f in FIELDS} == want, f"map {k}"
    return outs


def maps_for(p, rng):
    h, w = p.win_h, p.win_w
    gauss = np.zeros((h, w), dtype=np.int64)
    yy, xx = np.meshgrid(np.arange(h), np.arange(w), indexing="ij")
    for cy, cx in ((3, w - 2), (h - 1, 0)):
        d2 = ((yy - cy + h // 2) % h - h // 2) ** 2 + ((xx - cx + w // 2) % w - w // 2) ** 2
        gauss = np.maximum(gauss, (np.exp(-d2 / 8.0) * 2 ** 24).astype(np.int64))
    noise = rng.integers(-2**18, 2**18, (h, w))
    tie = np.zeros((h, w), dtype=np.int64)
    tie[5, 3] = tie[2, 9] = 1000   # equal maxima: the earlier one wins
    # equal maxima in one column: row 6 comes before row 1 in bit-reversed
    # column order, row 1 first in raster order
    tie_col = np.zeros((h, w), dtype=np.int64)
    tie_col[6 % h, 4] = tie_col[1, 4] = tie_col[3, 7] = 900
    full = rng.integers(-2**31, 2**31, (h, w))
    flat = np.full((h, w), 5, dtype=np.int64)
    # a peak between pixels, across the wrap: x 0.3 right of column w-1, y 0.4 above row 0
    d2 = ((yy + 0.4 + h // 2) % h - h // 2) ** 2 + ((xx - w + 1 - 0.3 + w // 2) % w - w // 2) ** 2
    between = (np.exp(-d2 / 8.0) * 2 ** 24).astype(np.int64) + noise // 64
    return [gauss + noise, tie, tie_col, full, flat, -np.abs(noise) - 10, between]


@pytest.mark.parametrize("order", ["raster", "columns"])
@pytest.mark.parametrize("shape", [(16, 16), (8, 32)])
def test_against_model(shape, order, rng):
    h, w = shape
    p = FixedParams(win_w=w, win_h=h, psr_exclude=5)
    maps = maps_for(p, rng)
    outs = check(p, maps, order)
    # the ties: the first maximum in raster order, whatever the order in
    assert (outs[1]["py"], outs[1]["px"]) == (2, 9)
    assert (outs[2]["py"], outs[2]["px"]) == (1, 4)
    # the model itself, spelled out for the first map (not only outputs_model)
    py, px, peak = peak_model(maps[0])
    dx, dy = displacement(px, py, p)
    assert (outs[0]["psr"], outs[0]["dx"], outs[0]["dy"]) == (psr_model(maps[0], py, px, p)[0],
                                                               dx, dy)
    # the peak between pixels: at (0, w-1), offsets towards +x and -y
    assert (outs[-1]["py"], outs[-1]["px"]) == (0, w - 1)
    assert outs[-1]["sub_x"] > 0 > outs[-1]["sub_y"]


def test_default_window(rng):
    p = FixedParams()
    r = rng.integers(-2**20, 2**20, (64, 64))
    r[40, 60] = 2**24
    r[40, 61] = 2**23          # a right neighbour halfway up: +x offset
    r[39, 60] = 2**24 - 1      # almost equal above: nearly -1/2 in y
    (got,) = check(p, [r])
    assert (got["dx"], got["dy"]) == (-4, -24)
    assert got["sub_x"] > 0 and got["sub_y"] < 0
    dut = PeakPsr(p)
    # the measured count of the document (docs/core.md); no timing assertion
    print(f"\n64x64, psr_exclude=11, subpix_frac=4: {got['clocks']} clocks from the last "
          f"sample to done, of them {dut.subpixel_clocks} for the sub-pixel step")


def neighbourhood_map(p, rng, py, px, b, ax, cx, ay, cy):
    """Background strictly below ``b`` (drawn down to the most negative
    value), the peak ``b`` at ``(py, px)``, its four neighbours given."""
    h, w = p.win_h, p.win_w
    lo = -(1 << (p.fft_width - 1))
    r = rng.integers(lo, b, (h, w))
    r[py, px] = b
    r[py, (px - 1) % w], r[py, (px + 1) % w] = ax, cx
    r[(py - 1) % h, px], r[(py + 1) % h, px] = ay, cy
    return r


@pytest.mark.parametrize("frac, fft_width, shape", [(4, 32, (8, 16)), (1, 32, (16, 8)),
                                                     (8, 12, (8, 8))])
def test_neighbourhoods(frac, fft_width, shape, rng):
    """The peak on every border (the neighbours wrap), flat tops, a == c,
    the extremes +-2**(F-1), values at the limits of fft_width."""
    h, w = shape
    p = FixedParams(win_w=w, win_h=h, psr_exclude=3, subpix_frac=frac, fft_width=fft_width)
    top, lo = (1 << (fft_width - 1)) - 1, -(1 << (fft_width - 1))
    b = top - 3
    half = 1 << (frac - 1)
    nb = lambda: int(rng.integers(b // 2, b))   # a neighbour below the peak
    # (py, px, ax, cx, ay, cy, (sx, sy) expected or None)
    cases = [(py, px, nb(), nb(), nb(), nb(), None)
             for py in (0, h // 2, h - 1) for px in (0, w // 2, w - 1)]
    cases += [
        # a == b needs the equal neighbour later in raster order: px = 0, py = 0
        (0, 0, b, b, b, b, (0, 0)),                        # flat tops both ways
        (0, 0, b, lo, b, lo, (-half, -half)),              # a == b: -2**(F-1)
        (1, 2, lo, b, lo, b, (half, half)),                # c == b: +2**(F-1)
        (1, w - 1, 7, 7, lo, lo, (0, 0)),                  # a == c
        (h - 1, 1, lo, top - 4, lo, top - 4, (half, half)),  # |c - a| near 2**fft_width
    ]
    maps = []
    for py, px, ax, cx, ay, cy, want in cases:
        r = neighbourhood_map(p, rng, py, px, b, ax, cx, ay, cy)
        assert peak_model(r)[:2] == (py, px)
        if want is not None:   # the case is what it claims to be
            got = subpixel(r, py, px, p)
            assert all(g == x for g, x in zip(got, want) if x is not None), (py, px, got)
        maps.append(r)
    check(p, maps)


def test_bad_order():
    with pytest.raises(ValueError, match="order='zigzag' must be 'raster' or 'columns'"):
        PeakPsr(FixedParams(win_w=8, win_h=8, psr_exclude=5), order="zigzag")


def test_exclude_too_small():
    with pytest.raises(ValueError, match="psr_exclude >= 3"):
        PeakPsr(FixedParams(win_w=8, win_h=8, psr_exclude=1))


def vertex_triples(rng, width, count):
    """``(a, b, c)`` with ``b >= a, c`` over the whole signed range, with
    the edge cases first."""
    lo, hi = -(1 << (width - 1)), (1 << (width - 1)) - 1
    t = [(lo, hi, lo), (lo, hi, hi), (hi, hi, lo), (hi, hi, hi), (lo, lo, lo), (0, 3, 2),
         (2, 3, 0), (hi - 1, hi, lo), (lo, hi, hi - 1), (-1, 0, -1), (lo + 1, lo + 1, lo)]
    for _ in range(count):
        span = 1 << int(rng.integers(1, width))   # small and large spreads
        b = int(rng.integers(lo + span, hi + 1))
        a, c = (int(v) for v in rng.integers(b - span, b + 1, 2))
        t.append((a, b, c))
    return t


@pytest.mark.parametrize("width, frac, q_width", [(32, 4, 32), (32, 8, 8), (12, 1, 1),
                                                  (12, 8, 48)])
def test_vertex(width, frac, q_width, rng):
    """ParabolaVertex on a divider of its own (``q_width`` quotient bits,
    ``psr_width`` in PeakPsr), many triples back to back, half of them
    flipped."""
    m = Module()
    m.submodules.vx = vx = ParabolaVertex(width, frac)
    m.submodules.div = div = SeqDivider(len(vx.dividend), len(vx.divisor), q_width)
    m.d.sync += div.start.eq(vx.start)   # the operands are there a clock after start
    m.d.comb += [div.n.eq(vx.dividend), div.d.eq(vx.divisor), vx.quotient.eq(div.q)]
    triples = vertex_triples(rng, width, 120)
    flips = [k % 2 for k in range(len(triples))]
    got = []

    async def bench(ctx):
        for (a, b, c), flip in zip(triples, flips):
            for port, v in ((vx.start, 1), (vx.flip, flip), (vx.a, a), (vx.b, b), (vx.c, c)):
                ctx.set(port, v)
            await ctx.tick()
            for port in (vx.start, vx.flip, vx.a, vx.b, vx.c):   # sampled at start only
                ctx.set(port, 0)
            await ctx.tick().until(div.done)
            got.append(ctx.get(vx.q))

    sim = Simulator(m)
    sim.add_clock(1e-8)
    sim.add_testbench(bench)
    sim.run()
    want = [(-1 if f else 1) * subpixel_model(a, b, c, frac)
            for (a, b, c), f in zip(triples, flips)]
    assert got == want
    assert {-(1 << (frac - 1)), 0, 1 << (frac - 1)} <= set(want)


@pytest.mark.parametrize("frac", range(1, 9))
def test_subpixel_model_vs_float(frac, rng):
    """subpixel_model rounds the float64 vertex to the nearest 2**-frac
    (ties away from zero), within [-1/2, 1/2]; 0 for a flat top."""
    lo, hi = -(1 << 31), (1 << 31) - 1
    b = rng.integers(lo + 2**20, hi, 3000)
    span = 2 ** rng.integers(0, 32, b.size)
    a = np.maximum(b - rng.integers(0, span + 1), lo)
    c = np.maximum(b - rng.integers(0, span + 1), lo)
    a[:50] = b[:50]           # a == b and c == b at the ends of the range
    c[50:100] = b[50:100]
    c[100:150] = a[100:150]   # a == c
    unit = 2.0 ** -frac
    for ai, bi, ci in zip(a.tolist(), b.tolist(), c.tolist()):
        q = subpixel_model(ai, bi, ci, frac)
        d = 2 * bi - ai - ci
        assert abs(q) <= 1 << (frac - 1)
        if d == 0:
            assert q == 0
            continue
        v = (ci - ai) / (2.0 * d)
        assert abs(q * unit - v) <= unit / 2, (ai, bi, ci)
        # exact: ties (|v| * 2**frac an odd multiple of 1/2) go away from zero
        x = abs(Fraction(ci - ai, 2 * d)) * (1 << frac)
        assert abs(q) == int(x + Fraction(1, 2))
    # exact ties, flat tops and the extremes
    assert subpixel_model(0, 3, 2, 1) == 1 and subpixel_model(2, 3, 0, 1) == -1
    assert subpixel_model(5, 5, 5, frac) == 0
    assert subpixel_model(0, 9, 9, frac) == 1 << (frac - 1)
    assert subpixel_model(9, 9, 0, frac) == -(1 << (frac - 1))


def test_subpixel_wraps():
    """subpixel takes the neighbours of a border peak from the opposite side."""
    p = FixedParams(win_w=8, win_h=8, psr_exclude=3)
    r = np.zeros((8, 8), dtype=np.int64)
    r[0, 0] = 100
    r[0, 7], r[0, 1] = 100, 0     # left neighbour wraps to column 7
    r[7, 0], r[1, 0] = 0, 100     # upper neighbour wraps to row 7
    assert subpixel(r, 0, 0, p) == (-8, 8)
