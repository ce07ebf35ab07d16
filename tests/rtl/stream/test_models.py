# SPDX-License-Identifier: BSD-2-Clause
"""The stream-side numpy models and the beat-level front-end reference."""

import numpy as np
import pytest

from rtl.stream.box_model import (big_window_pixels, beats_to_frame, box_mask, draw_box,
                                  frame_to_beats, pack_pixel, read_back_window, unpack_pixel)
from rtl.stream.decim_model import decimate, decimated_window
from rtl.stream.frontend_model import (FrontEndModel, default_controls, flatten_lines,
                                       frame_lines, window_top)
from rtl.stream.grey_model import grey_model
from rtl.stream.window_model import clamp_position, extract_window


def test_beat_words_follow_ug934(rng):
    f = np.zeros((1, 4, 3), dtype=np.uint8)
    f[0, 0] = (0x11, 0x22, 0x33)   # R, G, B of the leftmost pixel
    f[0, 3] = (0xAA, 0xBB, 0xCC)
    (word,), = frame_to_beats(f)
    assert word & 0xFFFFFF == 0x113322          # G low, then B, then R
    assert word >> 72 == 0xAACCBB
    assert pack_pixel(0x11, 0x22, 0x33) == 0x113322
    assert unpack_pixel(0x113322) == (0x11, 0x22, 0x33)
    g = rng.integers(0, 256, (7, 20, 3), dtype=np.uint8)
    np.testing.assert_array_equal(beats_to_frame(frame_to_beats(g)), g)
    with pytest.raises(ValueError, match="multiple of 4"):
        frame_to_beats(np.zeros((2, 6, 3), dtype=np.uint8))
    with pytest.raises(TypeError):
        frame_to_beats(np.zeros((2, 8, 3), dtype=np.int16))


def test_box_outline_brute_force(rng):
    fh, fw = 30, 44
    for _ in range(200):
        bx, by = int(rng.integers(-10, fw + 10)), int(rng.integers(-10, fh + 10))
        bw, bh = int(rng.integers(0, 30)), int(rng.integers(0, 30))
        t = int(rng.integers(1, 5))
        m = box_mask(fw, fh, bx, by, bw, bh, t)
        x0, y0 = bx - bw // 2, by - bh // 2
        for y in range(fh):
            for x in range(fw):
                inside = x0 <= x < x0 + bw and y0 <= y < y0 + bh
                d = min(x - x0, x0 + bw - 1 - x, y - y0, y0 + bh - 1 - y)
                assert m[y, x] == (inside and d < t), (bx, by, bw, bh, t, x, y)
    f = rng.integers(0, 256, (fh, fw, 3), dtype=np.uint8)
    out = draw_box(f, 20, 15, 10, 8, 2, (1, 2, 3))
    m = box_mask(fw, fh, 20, 15, 10, 8, 2)
    assert (out[m] == (1, 2, 3)).all() and (out[~m] == f[~m]).all()
    assert m.sum() == 10 * 8 - 6 * 4
    with pytest.raises(ValueError, match="thick"):
        draw_box(f, 1, 1, 4, 4, 0, (0, 0, 0))


@pytest.mark.parametrize("w,h,dtype", [(8, 8, np.uint8), (16, 8, np.uint8), (8, 8, np.uint16)])
def test_big_window_pixels_brute_force(w, h, dtype, rng):
    fh, fw = 24, 40
    top = np.iinfo(np.uint8).max if dtype == np.uint8 else 1023
    grey = rng.integers(0, top + 1, (fh, fw)).astype(dtype)
    for px, py in [(0, 0), (3, 5), (20, 12), (39, 23), (41, 2), (fw + w, 4), (100, 100), (6, 30)]:
        got = big_window_pixels(grey, px, py, w, h)
        want = [(y - (py - h), x - (px - w), grey[y, x],
                 px - w // 2 <= x < px + w // 2 and py - h // 2 <= y < py + h // 2)
                for y in range(py - h, py + h) for x in range(px - w, px + w)
                if 0 <= x < fw and 0 <= y < fh]
        assert [(int(r), int(c), int(g), bool(i)) for r, c, g, i in got] == \
            [(r, c, int(g), bool(i)) for r, c, g, i in want]
        # the clamped read-back at the capture's own centre is window_model's window
        cx, cy = clamp_position(px, py, fw, fh)
        cap = big_window_pixels(grey, cx, cy, w, h)
        assert cap["grey"].dtype == dtype       # 10-bit grey is not cut to 8 bits
        back = read_back_window(cap, cx, cy, cx, cy, w, h, fw, fh)
        assert back.dtype == dtype
        np.testing.assert_array_equal(back, extract_window(grey, cx, cy, w, h))
        # and every window up to half a window away, as the core reads them
        for dx, dy in [(-w // 2, 0), (w // 2, h // 2), (0, -h // 2)]:
            qx, qy = clamp_position(cx + dx, cy + dy, fw, fh)
            np.testing.assert_array_equal(read_back_window(cap, qx, qy, cx, cy, w, h, fw, fh),
                                          extract_window(grey, qx, qy, w, h))


def run_model(frames, ctls, model):
    outs = []
    k = 0
    for f in frames:
        for wd, u, l in flatten_lines(frame_lines(f)):
            outs.append(model.beat(wd, u, l, ctls[k] if u else None))
            k += u
    return outs


@pytest.mark.parametrize("w,h,grey_bits", [(8, 8, 8), (16, 8, 8), (8, 8, 10)])
def test_reference_agrees_with_numpy_models_on_good_frames(w, h, grey_bits, rng):
    fh, fw = 20, 48
    model = FrontEndModel(64, 32, w, h, grey_bits)
    frames, ctls = [], []
    for k in range(8):
        frames.append(rng.integers(0, 256, (fh, fw, 3), dtype=np.uint8))
        ctls.append(default_controls(
            grey_wr=int(rng.integers(256)), grey_wg=int(rng.integers(256)), grey_wb=int(rng.integers(256)),
            pos_x=int(rng.integers(0, fw + w)), pos_y=int(rng.integers(0, fh + h)), capture=1,
            box_en=k % 2, box_x=int(rng.integers(-5, fw + 5)) % 8192, box_y=int(rng.integers(0, fh + 5)),
            box_w=int(rng.integers(0, 30)), box_h=int(rng.integers(0, 20)), box_thick=int(rng.integers(4)),
            box_colour=int(rng.integers(1 << 24))))
    frames.append(np.zeros((1, fw, 3), dtype=np.uint8))   # the next start of frame
    ctls.append(default_controls())
    outs = run_model(frames, ctls, model)
    nb = fw // 4
    for k, (f, c) in enumerate(zip(frames[:-1], ctls)):
        got = beats_to_frame([outs[(k * fh + y) * nb:(k * fh + y + 1) * nb] for y in range(fh)])
        col = c["box_colour"]
        want = draw_box(f, c["box_x"], c["box_y"], c["box_w"], c["box_h"], c["box_thick"] + 1,
                        ((col >> 16) & 255, (col >> 8) & 255, col & 255)) if c["box_en"] else f
        np.testing.assert_array_equal(got, want, err_msg=f"frame {k}")
        grey = grey_model(f, (c["grey_wr"], c["grey_wg"], c["grey_wb"]), grey_bits)
        ref = big_window_pixels(grey, c["pos_x"], c["pos_y"], w, h)
        pix = [p for p, s in zip(model.pixels, model.pixel_sof) if s == k]
        assert [(p[2], p[1], p[0], p[3]) for p in pix] == \
            [(int(r["row"]), int(r["col"]), int(r["grey"]), bool(r["in_win"])) for r in ref]
        if pix:
            assert [p[4] for p in pix] == [True] + [False] * (len(pix) - 1)
            assert [p[5] for p in pix] == [False] * (len(pix) - 1) + [True]
    assert model.frame_count == 8 and (model.frame_w, model.frame_h) == (fw, fh)
    assert model.errors == dict.fromkeys(model.errors, 0) and model.aborts == 0
    assert not model.pending


def test_reference_counts_each_error_kind():
    m = FrontEndModel(64, 16, 8, 8)
    c = default_controls(capture=1, pos_x=4, pos_y=4)
    good = [[(0, 0)] * 4 for _ in range(3)]

    def feed(lines, sof=True):
        for k, (wd, u, l) in enumerate(flatten_lines(lines)):
            m.beat(wd, int(sof and k == 0) or u, l, c)

    feed(good)
    feed(good)                                     # height known from here: 3
    feed([[(0, 0)] * 4, [(0, 0)] * 3])             # early tlast
    assert m.errors["early_tlast"] == 1 and not m.in_sync and m.aborts == 1
    feed(good)
    feed([[(0, 0)] * 4, [(0, 0)] * 5])             # late tlast
    assert m.errors["late_tlast"] == 1
    feed(good)
    feed(good)
    feed([[(0, 0)] * 4], sof=False)                # a fourth line: missing SOF
    assert m.errors["missing_sof"] == 1
    feed(good)
    feed([[(0, 0)] * 4, [(0, 0), (0, 1), (0, 0), (0, 0)]])   # tuser mid-line
    assert m.errors["mid_sof"] == 1 and m.in_sync
    feed([[(0, 0)] * 17])                          # line 0 beyond max_width
    assert m.errors["late_tlast"] == 2
    # complete: 1st and 2nd good, the good before the late tlast, the pair
    # before the missing SOF, the good before the mid-line SOF and the 3-beat
    # frame that SOF started (completed by the next tuser)
    assert m.frame_count == 7
    assert (m.frame_w, m.frame_h) == (12, 1)


def test_reference_takes_the_position_at_the_window_top():
    """The decision rule: per line until decided, at the big window's first
    in-frame row; ``None`` keeps the values last latched; the position is
    fixed after the decision."""
    h, fh = 8, 30
    m = FrontEndModel(64, 32, 8, h)
    assert window_top(3, h) == 0 and window_top(20, h) == 12

    def frame(sof, per_line):
        """One 16-pixel frame: ``sof`` controls, ``per_line[y]`` the line
        values offered at line ``y`` (None: unchanged)."""
        for y in range(fh):
            for xb in range(4):
                c = sof if (y, xb) == (0, 0) else (per_line.get(y) if xb == 0 else None)
                m.beat(0, int((y, xb) == (0, 0)), int(xb == 3), c)
            yield m.decided

    def v(py, cap):
        return dict(pos_x=8, pos_y=py, pos_k=0, capture=cap)

    # top row 12 at the start of frame, moved to 16 at line 5, capture raised
    # at line 14: decided and captured at line 16
    dec = list(frame(default_controls(**v(20, 0)), {5: v(24, 0), 14: v(24, 1)}))
    assert dec.index(True) == 16 and m.captures[-1] == dict(sof=0, line=16, pos_x=8, pos_y=24, k=0)
    # raised at line 13 for a top row of 12: decided without capture at 12,
    # later changes ignored
    n = len(m.captures)
    dec = list(frame(default_controls(**v(20, 0)), {13: v(30, 1), 20: v(28, 1)}))
    assert dec.index(True) == 12 and len(m.captures) == n
    # window from row 0: decided at the start of frame
    dec = list(frame(default_controls(**v(3, 1)), {1: v(20, 1)}))
    assert all(dec) and m.captures[-1] == dict(sof=2, line=0, pos_x=8, pos_y=3, k=0)
    # top row below the frame: never decided, no capture
    n = len(m.captures)
    dec = list(frame(default_controls(**v(fh + h, 1)), {}))
    assert not any(dec) and len(m.captures) == n
    with pytest.raises(ValueError, match="lack"):
        m.beat(0, 1, 0, dict(pos_x=0))


def big_window_cells(grey, px, py, k, w, h):
    """Brute force: the big window's cells at step ``2**k`` that hold at
    least one frame pixel, raster order, as (grey, col, row, in_win) with
    grey ``(sum of the cell's frame pixels + (s*s >> 1)) >> 2k``."""
    fh, fw = grey.shape
    s = 1 << k
    cu, cv = px >> k, py >> k
    out = []
    for v in range(max(cv - h, 0), cv + h):
        for u in range(max(cu - w, 0), cu + w):
            if u * s >= fw or v * s >= fh:
                continue
            total = int(grey[v * s:(v + 1) * s, u * s:(u + 1) * s].astype(np.int64).sum())
            inw = cu - w // 2 <= u < cu + w // 2 and cv - h // 2 <= v < cv + h // 2
            out.append(((total + (s * s >> 1)) >> (2 * k), u - (cu - w), v - (cv - h), inw))
    return out


@pytest.mark.parametrize("k", [0, 1, 2, 3, 4])
def test_reference_cells_are_the_decimated_frame(k, rng):
    """At every step the capture of a good frame is the big window's cells in
    raster order with ``first``/``last`` on the first and last: the whole
    cells are ``decimate(grey, k)`` at ``(col + cu - W, row + cv - H)``, the
    partial ones at the right and bottom edges the rounded sum of the pixels
    present. Frames of known height (the last line is known) and of unknown
    height (the partial last row leaves at the next start of frame) alike;
    ``pos_k`` above ``decim_max`` is ``decim_max``."""
    w = h = 8
    s = 1 << k
    dmax = 4
    whole = partial = 0
    for trial in range(12):
        fw = 4 * int(rng.integers(1, 24))
        fh = int(rng.integers(1, 50))
        px = int(rng.integers(0, fw + w * s))
        py = int(rng.integers(0, fh + h * s))
        known = trial % 2 == 1
        frame = rng.integers(0, 256, (fh, fw, 3), dtype=np.uint8)
        weights = tuple(int(x) for x in rng.integers(0, 256, 3))
        grey_bits = 10 if trial % 3 == 0 else 8
        model = FrontEndModel(96, 64, w, h, grey_bits, dmax)
        pos_k = k if k < dmax else int(rng.integers(dmax, 8))
        ctl = default_controls(grey_wr=weights[0], grey_wg=weights[1], grey_wb=weights[2],
                               pos_x=px, pos_y=py, pos_k=pos_k, capture=1)
        frames = [frame, frame] if known else [frame]
        frames.append(np.zeros((1, fw, 3), dtype=np.uint8))   # the next start of frame
        run_model(frames, [ctl] * (len(frames) - 1) + [default_controls()], model)
        grey = grey_model(frame, weights, grey_bits)
        pix = [p for p, f in zip(model.pixels, model.pixel_sof) if f == len(frames) - 2]
        ref = big_window_cells(grey, px, py, k, w, h)
        assert [p[:4] for p in pix] == ref, f"trial {trial}: {fw}x{fh} centre ({px}, {py})"
        if not pix:
            continue
        assert [p[4] for p in pix] == [True] + [False] * (len(pix) - 1)
        assert [p[5] for p in pix] == [False] * (len(pix) - 1) + [True]
        cap, = [c for c in model.captures if c["sof"] == len(frames) - 2]
        assert cap["line"] == window_top(py, h, k) and cap["k"] == k
        if fw >> k and fh >> k:
            dec = decimate(grey, k)
            cu, cv = px >> k, py >> k
            for g, col, row, *_ in pix:
                u, v = col + cu - w, row + cv - h
                if u < fw >> k and v < fh >> k:
                    assert g == dec[v, u]
                    whole += 1
                else:
                    partial += 1
    assert whole > 0 and (partial > 0 or k == 0)


def test_reference_window_reads_back_the_decimated_window(rng):
    """A capture at step 2**k centred on a clamped position gives, with the
    edge replication of ``window_model`` in cells, ``decimated_window``."""
    w = h = 8
    for k in (1, 2, 3):
        fh, fw = 8 * (1 << k) + 3, 4 * (5 << k) + 4
        frame = rng.integers(0, 256, (fh, fw, 3), dtype=np.uint8)
        grey = grey_model(frame, (77, 150, 29), 8)
        for _ in range(4):
            cx, cy = int(rng.integers(0, fw)), int(rng.integers(0, fh))
            model = FrontEndModel(256, 64, w, h, 8, 4)
            run_model([frame, np.zeros((1, fw, 3), dtype=np.uint8)],
                      [default_controls(pos_x=cx, pos_y=cy, pos_k=k, capture=1),
                       default_controls()], model)
            cap = {(p[2], p[1]): p[0] for p in model.pixels}
            dw, dh = fw >> k, fh >> k
            cu, cv = cx >> k, cy >> k
            # the cells of the tracking window, edge cells replicated
            got = np.array([[cap[(min(max(v, 0), dh - 1) - (cv - h),
                                  min(max(u, 0), dw - 1) - (cu - w))]
                             for u in range(cu - w // 2, cu + w // 2)]
                            for v in range(cv - h // 2, cv + h // 2)])
            np.testing.assert_array_equal(got, decimated_window(grey, cx, cy, k, w, h))


def test_window_top_at_a_step():
    assert window_top(20, 8) == 12
    assert window_top(20, 8, 1) == 4          # cell row 10 - 8 = 2, line 4
    assert window_top(39, 8, 2) == 4          # cell row 9 - 8 = 1
    assert window_top(100, 8, 3) == 32        # cell row 12 - 8 = 4
    assert window_top(60, 8, 3) == 0
    assert all(window_top(y, 8, k) % (1 << k) == 0 for y in range(300) for k in range(5))
