# SPDX-License-Identifier: BSD-2-Clause
"""The size-adaptive window's models: cell means against float64, the cell
window against the whole decimated frame, the position rule at a step
against its float64 form, the step the PS chooses, and the fixed model and
float reference working on cells together."""

import math

import numpy as np
import pytest

from rtl.position_model import clamp_decim, fit_decim, new_coordinate
from rtl.spec.params import FixedParams
from rtl.stream.decim_model import (cell_pixel_index, check_decim, decimate, decimated_size,
                                    decimated_window, window_cells)
from rtl.stream.grey_model import grey_model
from sim.model import FixedTracker
from sw_ps import driver
from sw_ps.float_tracker import FloatTracker
from sw_ps.init import WINDOW_PER_TARGET, sampling_step
from sw_ps.ops import RegWrite

P = FixedParams()
W8 = P.grey_weights


@pytest.mark.parametrize("k", range(P.decim_max + 1))
@pytest.mark.parametrize("bits", (8, 10))
def test_cell_means_against_float(rng, k, bits):
    """Each cell is its float64 mean rounded half up: within 1/2 of a grey
    level, exactly the rounding of the mean for every cell."""
    top = (1 << bits) - 1
    g = rng.integers(0, top + 1, (37, 53)).astype(np.uint16 if bits > 8 else np.uint8)
    d = decimate(g, k)
    s = 1 << k
    dw, dh = decimated_size(53, 37, k)
    assert d.shape == (dh, dw) and d.dtype == g.dtype
    mean = g[:dh * s, :dw * s].astype(np.float64).reshape(dh, s, dw, s).mean(axis=(1, 3))
    np.testing.assert_array_equal(d, np.floor(mean + 0.5).astype(g.dtype))
    # extremes: all-max cells stay at max (no overflow), all-zero stay 0
    assert decimate(np.full((s, s), top, g.dtype), k)[0, 0] == top
    assert decimate(np.zeros((s, 2 * s), g.dtype), k).tolist() == [[0, 0]]


def test_whole_cells_only():
    g = np.zeros((20, 20), np.uint8)
    assert decimate(g, 3).shape == (2, 2)          # 20 = 2*8 + 4: the partial cells go
    with pytest.raises(ValueError, match="no whole 32x32 cell"):
        decimate(g, 5)
    with pytest.raises(ValueError, match="2-D"):
        decimate(np.zeros((4, 4, 3), np.uint8), 1)


@pytest.mark.parametrize("k", range(P.decim_max + 1))
def test_window_cells_is_a_cut_of_the_decimated_frame(rng, k):
    """The window the model reads (grey of its own pixels only) equals the
    window cut from the whole decimated frame, centres inside, at and
    beyond every edge."""
    f = rng.integers(0, 256, (300, 404, 3), dtype=np.uint8)
    grey = grey_model(f, W8, 8)
    for cx, cy in [(0, 0), (403, 299), (200, 150), (17, 290), (-40, 500), (5000, 7)]:
        got = window_cells(f, cx, cy, k, 16, 8, W8, 8)
        np.testing.assert_array_equal(got, decimated_window(grey, cx, cy, k, 16, 8),
                                      err_msg=f"k={k} centre=({cx}, {cy})")
    fy, fx = cell_pixel_index(200, 150, k, 16, 8, 404, 300)
    assert len(fy) == 8 << k and len(fx) == 16 << k


def test_new_coordinate_against_float(rng):
    """The integer rule equals floor(cell middle + (d + sub) * s + 1/2) in
    exact arithmetic, for every step, both signs and sub-pixel extremes."""
    f = P.subpix_frac
    for _ in range(2000):
        k = int(rng.integers(0, P.decim_max + 1))
        c = int(rng.integers(0, 4096))
        d = int(rng.integers(-32, 32))
        sub = int(rng.integers(-(1 << (f - 1)), (1 << (f - 1)) + 1))
        s = 1 << k
        want = (c >> k) * s + math.floor((s - 1) / 2 + (d + sub / (1 << f)) * s + 0.5)
        assert new_coordinate(c, k, d, sub, f) == want, (c, k, d, sub)
    # k = 0: the old rule plus the rounded offset
    assert new_coordinate(100, 0, 3, 0, f) == 103
    assert new_coordinate(100, 0, 3, (1 << (f - 1)) - 1, f) == 103
    assert new_coordinate(100, 0, -3, -(1 << (f - 1)), f) == 97    # 96.5 rounds up


def test_fit_and_clamp_decim():
    assert fit_decim(4, 3840, 2160) == 4
    assert fit_decim(4, 8, 2160) == 3
    assert fit_decim(4, 4, 2) == 1
    assert fit_decim(3, 1, 1) == 0
    assert clamp_decim(7, P.decim_max) == P.decim_max and clamp_decim(2, 4) == 2
    with pytest.raises(ValueError, match="decim=5 must be an int in 0..4"):
        check_decim(5, 4)
    with pytest.raises(ValueError, match="decim=True"):
        check_decim(True, 4)


def test_sampling_step_covers_16_to_1000_px():
    """The PS's step: a 64-px window covers targets from 16 px (k = 0) to
    1000 px (k = 4), 1.25x the geometric mean size, nearest in log2."""
    assert sampling_step(16, 16) == 0
    assert sampling_step(25, 101) == 0            # Jogging-1's runner
    assert sampling_step(107, 87) == 1            # Car4
    assert sampling_step(1000, 1000) == P.decim_max
    assert sampling_step(5000, 3000) == P.decim_max
    for side in (20, 40, 80, 160, 320, 640):
        k = sampling_step(side, side)
        ratio = WINDOW_PER_TARGET * side / (P.win_w << k)
        assert 2 ** -0.5 <= ratio <= 2 ** 0.5 or k in (0, P.decim_max), side
    with pytest.raises(ValueError, match="box_w=0 must be a positive number"):
        sampling_step(0, 10)


def test_driver_writes_the_step():
    seq = driver.configure(100, 50, 20, 20, decim=3)
    ops = list(seq)
    init = [op for op in ops if isinstance(op, RegWrite) and op.name == "INIT_POS"]
    assert init and init[0].fields == dict(x=100, y=50, decim=3)
    with pytest.raises(ValueError, match="decim=5 must be an int in 0..4"):
        list(driver.configure(100, 50, 20, 20, decim=5))


def _moving_scene(rng, k, n=6, size=(360, 640)):
    """A textured square (about 1.25 windows wide at step 2**k) moving on
    a smooth background."""
    h, w = size
    side = int(P.win_w * (1 << k) / WINDOW_PER_TARGET)
    tex = rng.integers(0, 256, (side // 4 + 1, side // 4 + 1, 3), dtype=np.uint8)
    tex = np.kron(tex, np.ones((4, 4, 1), np.uint8))[:side, :side]
    frames, boxes = [], []
    for t in range(n):
        f = np.full((h, w, 3), 90, np.uint8)
        x0, y0 = 40 + 3 * t, 30 + 2 * t
        f[y0:y0 + side, x0:x0 + side] = tex
        frames.append(f)
        boxes.append((x0, y0, side, side))
    return frames, boxes


@pytest.mark.parametrize("k", (1, 2))
def test_trackers_follow_at_a_step(rng, k):
    """The fixed model and the float reference (same grey, exact cell
    means) choose the same step, follow a moving target to within a cell
    and agree with each other to within one cell every frame."""
    frames, boxes = _moving_scene(rng, k)
    fx = FixedTracker(kernel=False).init(frames[0], boxes[0])
    fl = FloatTracker().init(frames[0], boxes[0])
    assert fx.decim == fl.decim == k
    s = 1 << k
    for f, b in zip(frames[1:], boxes[1:]):
        a, r = fx.step(f), fl.step(f)
        gx, gy = b[0] + b[2] / 2, b[1] + b[3] / 2
        assert a.k == k and abs(a.cx - gx) <= s and abs(a.cy - gy) <= s, (a.cx, a.cy, gx, gy)
        assert abs(a.cx - r.cx) <= s and abs(a.cy - r.cy) <= s


def test_model_lowers_the_step_for_a_small_frame():
    """INIT_POS.decim with no whole cell in the frame: the model lowers it
    and flags pos_clamped, as the core does while idle."""
    t = FixedTracker(kernel=False)
    t.frame_size = (64, 12)
    t.start_at(10, 5, decim=4)
    assert t.decim == 3 and t.flags.pos_clamped
    t2 = FixedTracker(kernel=False)
    t2.start_at(10, 5, decim=7)
    assert t2.decim == P.decim_max
