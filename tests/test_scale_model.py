# SPDX-License-Identifier: BSD-2-Clause
"""The scale search's model (rtl/scale_model.py) and its use in the fixed
model and the float reference."""

import numpy as np
import pytest

from rtl import scale_model as sm
from rtl.position_model import new_coordinate
from rtl.spec.params import FixedParams
from rtl.spec.regmap import SIZE_FRAC, SIZE_WIDTH
from rtl.stream.decim_model import cell_grid, decimated_size, window_cells
from sim.model import FixedTracker
from sim.zoom_scene import zoom_frames
from sw_ps.float_tracker import FloatTracker

P = FixedParams()
ONE = sm.one(P)


def _frame(seed, h=300, w=420):
    return np.random.default_rng(seed).integers(0, 256, (h, w, 3), dtype=np.uint8)


def _scaled(frame, cx, cy, k, z, cap=None):
    fcw, fch = decimated_size(frame.shape[1], frame.shape[0], k)
    cap = cap or (cx, cy)
    bounds = sm.big_bounds(cap[0] >> k, cap[1] >> k, fcw, fch, P)
    return sm.scaled_window(lambda ys, xs: cell_grid(frame, ys, xs, k, P.grey_weights, 8),
                            cx >> k, cy >> k, z, P.win_w, P.win_h, bounds, P)


@pytest.mark.parametrize("k", [0, 1, 2])
@pytest.mark.parametrize("centre", [(210, 150), (3, 2), (419, 299), (40, 280)])
def test_one_cell_a_sample_is_the_unscaled_window(k, centre):
    frame = _frame(11 + k)
    want = window_cells(frame, *centre, k, P.win_w, P.win_h, P.grey_weights, 8)
    np.testing.assert_array_equal(_scaled(frame, *centre, k, ONE), want)


@pytest.mark.parametrize("seed", range(6))
def test_bilinear_against_float64(seed):
    """Like for like: the same Q.scale_frac sample positions, float64
    bilinear weights. The fixed result rounds once (0.5) and quantises each
    weight to 1/2**bilin_frac, which moves a value by at most the largest
    neighbour difference times 2**-bilin_frac per axis."""
    rng = np.random.default_rng(seed)
    print(f"seed {seed}")
    frame = _frame(100 + seed)
    grey = cell_grid(frame, np.arange(300), np.arange(420), 0, P.grey_weights, 8).astype(float)
    z = int(rng.integers(ONE // 4, ONE * 103 // 100))
    cx, cy = int(rng.integers(60, 360)), int(rng.integers(60, 240))
    got = _scaled(frame, cx, cy, 0, z)
    zf = P.scale_frac
    u = ((cx << zf) + (np.arange(P.win_w) - P.win_w // 2) * z) / (1 << zf)
    v = ((cy << zf) + (np.arange(P.win_h) - P.win_h // 2) * z) / (1 << zf)
    x0, y0 = np.floor(u).astype(int), np.floor(v).astype(int)
    fx, fy = u - x0, v - y0
    a, b = grey[np.ix_(y0, x0)], grey[np.ix_(y0, x0 + 1)]
    c, d = grey[np.ix_(y0 + 1, x0)], grey[np.ix_(y0 + 1, x0 + 1)]
    top = a * (1 - fx) + b * fx
    bot = c * (1 - fx) + d * fx
    want = top * (1 - fy[:, None]) + bot * fy[:, None]
    q = 2.0 ** -P.bilin_frac
    spread = np.maximum.reduce([abs(b - a), abs(d - c), abs(c - a), abs(d - b)])
    bound = 0.5 + 2 * q * spread + 1e-9
    err = np.abs(got - want)
    assert np.all(err <= bound), f"seed {seed}: worst excess {np.max(err - bound):.3f}"


def test_window_past_the_big_window_reads_its_edge():
    """A window at the new position reaching past the captured big window
    reads the big window's edge cells, never a wrapped address."""
    frame = _frame(5, 600, 800)
    cap = (400, 300)
    cx = cap[0] + 40       # the window at z > 1 reaches beyond cap + 64
    win = _scaled(frame, cx, 300, 0, ONE * 102 // 100, cap)
    edge = cap[0] - P.win_w + P.big_w - 1
    col = cell_grid(frame, np.arange(600), np.array([edge]), 0, P.grey_weights, 8)[:, 0]
    # the last columns of the window all lie past the edge: they equal it
    rows = sm.axis(300, ONE * 102 // 100, P.win_h, 300 - P.win_h, 300 + P.win_h - 1, P)
    assert np.all(win[:, -1] == sm.bilinear(col[rows[0]], col[rows[0]], col[rows[1]],
                                           col[rows[1]], 0, rows[2], P))


@pytest.mark.parametrize("seed", range(4))
def test_scaled_coordinate_at_one_is_new_coordinate(seed):
    rng = np.random.default_rng(seed)
    for _ in range(200):
        c, k = int(rng.integers(0, 4000)), int(rng.integers(0, 5))
        d, sub = int(rng.integers(-32, 32)), int(rng.integers(-8, 9))
        assert sm.scaled_coordinate(c, k, d, sub, ONE, P) == new_coordinate(c, k, d, sub, 4), \
            f"seed {seed}: c={c} k={k} d={d} sub={sub}"


def test_scaled_coordinate_scales_the_displacement():
    # 10 samples of half a cell at step 4 are 20 pixels
    assert sm.scaled_coordinate(1000, 2, 10, 0, ONE // 2, P) - ((1000 >> 2) << 2) == 20 + 2


def test_choose_margin_and_order():
    assert sm.choose([100, 150, None], 60) == 0
    assert sm.choose([100, 161, None], 60) == 1
    assert sm.choose([100, 161, 161], 60) == 1       # the up one must beat the down one
    assert sm.choose([100, 161, 162], 60) == 2
    assert sm.choose([100, None, 170], 60) == 2
    assert sm.choose([100, 50, 90], 0) == 0


def test_allowed_bounds():
    assert not sm.allowed(1, ONE + 1, 0, P.decim_max, 48, P)   # no larger step to go to
    assert sm.allowed(1, ONE + 1, 0, P.decim_max - 1, 48, P)
    assert not sm.allowed(-1, ONE // 4 - 1, 0, 0, 48, P)       # the smallest scale
    assert sm.allowed(-1, ONE // 4 - 1, 0, 1, 48, P)
    assert not sm.allowed(1, ONE, 48, 0, 48, P)                # the runaway bound
    assert sm.allowed(-1, ONE, 48, 1, 48, P)
    assert not sm.allowed(-1, ONE, -48, 1, 48, P)


def test_renormalise_and_size():
    assert sm.renormalise(ONE + 80, 2, P) == ((ONE + 80) >> 1, 3)
    assert sm.renormalise(ONE // 2 - 1, 2, P) == ((ONE // 2 - 1) << 1, 1)
    assert sm.renormalise(ONE // 2 - 1, 0, P) == (ONE // 2 - 1, 0)
    assert sm.renormalise(ONE + 80, P.decim_max, P) == (ONE + 80, P.decim_max)
    w = 100 << SIZE_FRAC
    assert sm.size_after((w, w), 1, 20) == (w + (w * 20 >> 10),) * 2
    assert sm.size_after((w, w), -1, 20) == (w - (w * 20 >> 10),) * 2
    top = (1 << SIZE_WIDTH) - 1
    assert sm.size_after((top, 5), 1, 255) == (top, 6)


@pytest.mark.parametrize("grow", [1.015, 1 / 1.015])
@pytest.mark.parametrize("cls", [FixedTracker, FloatTracker])
def test_box_follows_a_scaling_target(grow, cls):
    frames, box = zoom_frames(30, grow)
    t = cls(scale_step=20, scale_margin=0.5).init(frames[0], box)
    for f in frames[1:]:
        _, out = t.update(f)
    want = box[2] * grow ** 29
    assert abs(out[2] - want) < abs(box[2] - want) / 2, (out, want)
    assert (t.n > 0) == (grow > 1)


def test_scale_off_keeps_the_box_and_one_cell():
    frames, box = zoom_frames(12, 1.02)
    t = FixedTracker(scale_step=0).init(frames[0], box)
    for f in frames[1:]:
        _, out = t.update(f)
        assert (t.z, t.n) == (ONE, 0)
    assert out[2:] == (box[2], box[3])


def test_position_pass():
    """The PL moves the window by the centre pass (``position_pass``
    "centre"); the what-if "winner" moves it by the scale search's winner.
    The two agree with the search off and differ on a scaling target."""
    with pytest.raises(ValueError, match="position_pass='best' must be 'centre'"):
        FixedTracker(position_pass="best")
    frames, box = zoom_frames(16, 1.03, shift=2)
    runs = {}
    for step in (0, 20):
        for rule in ("centre", "winner"):
            t = FixedTracker(scale_step=step, position_pass=rule).init(frames[0], box)
            runs[step, rule] = [t.step(f) for f in frames[1:]]
    pos = {key: [(r.cx, r.cy) for r in rs] for key, rs in runs.items()}
    assert pos[0, "centre"] == pos[0, "winner"]
    assert pos[20, "centre"] != pos[20, "winner"]
    # the candidates won on some frames, and the scale followed the target
    assert any(r.scale_won != 0 for r in runs[20, "centre"])
    assert runs[20, "centre"][-1].n > 0
