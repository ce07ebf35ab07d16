# SPDX-License-Identifier: BSD-2-Clause
"""Lane selection of the big and tracking windows (xInBigRange/yInBigRange,
xInRange/yInRange) against the numpy model, at every alignment modulo 4, at
the frame edges and corners and partly or wholly outside the frame; at the
steps ``2**k`` against the cell bounds computed pixel by pixel."""

import numpy as np
import pytest
from amaranth.sim import Simulator

from rtl.stream.box_model import big_window_pixels
from rtl.stream.select import WindowSelect

FW, FH = 40, 24


def positions(w, h):
    xs = sorted({0, 1, 2, 3, w // 2, w - 1, w, w + 1, w + 2, w + 3, 17, 18, 19, 20,
                 FW - w, FW - 3, FW - 2, FW - 1, FW, FW + w - 1, FW + w, FW + w + 1, 8191})
    ys = sorted({0, 1, h // 2, h - 1, h, FH // 2, FH - h, FH - 1, FH, FH + h - 1, FH + h, 4095})
    return [(x, y) for x in xs for y in ys if 0 <= x < 8192 and 0 <= y < 4096]


def hw_selection(w, h, pos, k=0):
    """Run the comb component over every beat of a FW x FH frame for each
    centre at step ``2**k``; returns per centre the list (row, col, x, y,
    in_win) in raster order plus the row_last / right_edge observations, and
    checks the cell and subrow boundary flags of every beat."""
    dut = WindowSelect(w, h, xb_width=4, y_width=5)
    s = 1 << k
    res = {}

    async def bench(ctx):
        ctx.set(dut.pos_k, k)
        for px, py in pos:
            ctx.set(dut.pos_x, px)
            ctx.set(dut.pos_y, py)
            sel, edges = [], []
            for yy in range(FH):
                ctx.set(dut.y, yy)
                assert (ctx.get(dut.sub_first), ctx.get(dut.sub_last)) == \
                    (yy % s == 0, yy % s == s - 1), f"subrow flags of line {yy} at k = {k}"
                for xb in range(FW // 4):
                    ctx.set(dut.xb, xb)
                    big, win, col, row = (ctx.get(dut.big), ctx.get(dut.win), ctx.get(dut.col),
                                          ctx.get(dut.row))
                    assert (ctx.get(dut.cell_start), ctx.get(dut.cell_end)) == \
                        ((4 * xb) % s == 0, (4 * xb + 4) % s == 0), f"cell flags of beat {xb}"
                    for p in range(4):
                        if big >> p & 1:
                            # lane p is in the beat's cell p >> k (k <= 2) or in lane 0's
                            c = (col + (p >> k)) % (2 * w)
                            sel.append((row, c, 4 * xb + p, yy, win >> p & 1))
                        else:
                            assert not win >> p & 1, "a tracking-window lane outside the big window"
                    if big:
                        edges.append((xb, yy, ctx.get(dut.row_last), ctx.get(dut.right_edge)))
            res[(px, py)] = (sel, edges)

    sim = Simulator(dut)
    sim.add_testbench(bench)
    sim.run()
    return res


@pytest.mark.parametrize("w,h", [(8, 8), (16, 8)])
def test_selection_matches_model(w, h, rng):
    grey = rng.integers(0, 256, (FH, FW), dtype=np.uint8)
    pos = positions(w, h)
    res = hw_selection(w, h, pos)
    nonempty = partial = 0
    for (px, py), (sel, edges) in res.items():
        ref = big_window_pixels(grey, px, py, w, h)
        want = [(int(r["row"]), int(r["col"]), int(r["col"]) + px - w, int(r["row"]) + py - h,
                 int(r["in_win"])) for r in ref]
        assert sel == want, f"centre ({px}, {py})"
        nonempty += bool(want)
        partial += 0 < len(want) < 4 * w * h
        if want:
            # the last selected beat of each line is flagged right_edge (or is
            # the frame's last beat); the bottom row is flagged row_last
            last_row = max(r[3] for r in want)
            for xb, yy, row_last, redge in edges:
                line = [s for s in want if s[3] == yy]
                is_last_beat = xb == max(s[2] for s in line) // 4
                if xb < FW // 4 - 1:
                    assert redge == is_last_beat, f"right_edge at ({xb}, {yy}) centre ({px}, {py})"
                assert row_last == (yy == py + h - 1), f"row_last at line {yy}"
                assert yy <= last_row
    assert nonempty > len(pos) // 3 and partial > 10, "the positions must cover the edge cases"


def cell_selection(px, py, k, w, h):
    """Brute force at step ``2**k``: the frame pixels of the big window's
    cells as (row, col, x, y, in_win) in raster order."""
    cu, cv = px >> k, py >> k
    out = []
    for y in range(FH):
        for x in range(FW):
            u, v = x >> k, y >> k
            if cu - w <= u < cu + w and cv - h <= v < cv + h:
                inw = cu - w // 2 <= u < cu + w // 2 and cv - h // 2 <= v < cv + h // 2
                out.append((v - (cv - h), u - (cu - w), x, y, int(inw)))
    return out


@pytest.mark.parametrize("k", [1, 2, 3, 4])
def test_selection_of_cells(k, rng):
    """Whole cells of ``2**k`` pixels: the big and tracking windows' cell
    bounds around the cell of the centre, clipped by every frame edge, with
    the cell column and row; the last selected beat of a line is the
    right edge, the last line of the window's last cell row the bottom."""
    w = h = 8
    s = 1 << k
    xs = sorted({0, s - 1, s, FW - 1, FW, w * s, (w + 1) * s - 1, (w - 1) * s + 3}
                | {int(x) for x in rng.integers(0, FW + w * s, 4)})
    ys = sorted({0, s, FH - 1, h * s + 1} | {int(y) for y in rng.integers(0, FH + h * s, 2)})
    pos = [(x, y) for x in xs for y in ys]
    res = hw_selection(w, h, pos, k)
    clipped = 0
    for (px, py), (sel, edges) in res.items():
        want = cell_selection(px, py, k, w, h)
        assert sel == want, f"centre ({px}, {py}) at k = {k}"
        clipped += 0 < len(want) < 4 * w * h * s * s
        cv = py >> k
        for xb, yy, row_last, redge in edges:
            line = [p[2] for p in want if p[3] == yy]
            if xb < FW // 4 - 1:
                assert redge == (xb == max(line) // 4), f"right_edge at ({xb}, {yy})"
            assert row_last == (yy == (cv + h) * s - 1), f"row_last at line {yy}"
    assert clipped > len(pos) // 3, "the centres must clip the window at the frame's edges"


@pytest.mark.parametrize("kw,match", [(dict(win_w=12), "win_w=12"), (dict(win_h=2048), "win_h=2048"),
                                      (dict(xb_width=0), "xb_width"), (dict(lanes=3), "lanes"),
                                      (dict(decim_max=7), "decim_max=7")])
def test_bad_parameters(kw, match):
    with pytest.raises(ValueError, match=match):
        WindowSelect(**kw)
