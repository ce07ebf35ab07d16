# SPDX-License-Identifier: BSD-2-Clause
"""Both trackers at the frame borders, on degenerate content and on bad input."""

import numpy as np
import pytest

from rtl.spec.params import FixedParams
from sim.model import FixedTracker
from sw_ps.float_tracker import FloatTracker
from sw_ps.init import InitConfig

TRACKERS = [FixedTracker, FloatTracker]
FAST = InitConfig(n_samples=4)


def scene(rng, h=120, w=160):
    import cv2
    low = rng.integers(0, 256, (h // 8, w // 8, 3)).astype(np.uint8)
    return cv2.resize(low, (w, h), interpolation=cv2.INTER_CUBIC)


@pytest.mark.parametrize("cls", TRACKERS)
@pytest.mark.parametrize("box", [(0, 0, 20, 20), (145, 105, 20, 20), (-10, -10, 21, 21),
                                 (130, -5, 40, 30), (0, 95, 30, 40)])
def test_box_at_or_beyond_border(cls, box, rng):
    frame = scene(rng)
    t = cls(init_config=FAST).init(frame, box)
    for _ in range(3):
        ok, b = t.update(frame)
        assert ok
        cx, cy = b[0] + b[2] / 2, b[1] + b[3] / 2
        assert 0 <= cx < 160 and 0 <= cy < 120


@pytest.mark.parametrize("cls", TRACKERS)
def test_static_scene_stays_put(cls, rng):
    frame = scene(rng)
    t = cls(init_config=FAST).init(frame, (60, 40, 30, 30))
    for _ in range(4):
        r = t.step(frame)
        assert (r.cx, r.cy) == (75, 55)


@pytest.mark.parametrize("cls", TRACKERS)
@pytest.mark.parametrize("fill", [0, 128, 255])
def test_constant_frames_give_defined_output(cls, fill):
    frame = np.full((100, 100, 3), fill, np.uint8)
    t = cls(init_config=FAST).init(frame, (40, 40, 20, 20))
    for _ in range(3):
        r = t.step(frame)
        assert (r.cx, r.cy) == (50, 50)
        assert np.all(np.isfinite(np.asarray(r.response, dtype=np.float64)))
        assert np.isfinite(float(r.psr))


def test_fixed_constant_frame_is_b_zero_case():
    p = FixedParams(reg=0.0)
    t = FixedTracker(p, init_config=FAST).init(np.zeros((80, 80, 3), np.uint8), (30, 30, 20, 20))
    assert all(int(v) == 0 for v in t.b.flat)
    assert t.flags.div_by_zero
    assert all(int(v) == 0 for v in t.h_re.flat)
    r = t.step(np.zeros((80, 80, 3), np.uint8))
    assert r.peak == 0 and r.psr == 0 and not np.any(r.response)


@pytest.mark.parametrize("cls", TRACKERS)
def test_bad_input(cls, rng):
    frame = scene(rng)
    t = cls(init_config=FAST)
    with pytest.raises(TypeError, match="float32"):
        t.init(frame.astype(np.float32), (10, 10, 20, 20))
    with pytest.raises(ValueError, match=r"\(120, 160\)"):
        t.init(frame[..., 0], (10, 10, 20, 20))
    with pytest.raises(ValueError, match="outside the 160x120 frame"):
        t.init(frame, (500, 10, 20, 20))
    with pytest.raises(ValueError, match="non-positive"):
        t.init(frame, (10, 10, 0, 20))
    with pytest.raises(TypeError, match="four numbers"):
        t.init(frame, (10, 10))
    with pytest.raises(RuntimeError, match="init"):
        t.step(frame)
    with pytest.raises(ValueError, match="psr_threshold"):
        cls(psr_threshold=-1)
    with pytest.raises(TypeError, match="FixedParams"):
        cls(params={"win_w": 64})


def test_non_square_window_runs(rng):
    p = FixedParams(win_w=128, win_h=64)
    frame = scene(rng, 200, 300)
    for cls in TRACKERS:
        t = cls(p, init_config=FAST).init(frame, (100, 80, 40, 30))
        r = t.step(frame)
        assert (r.cx, r.cy) == (120, 95)


@pytest.mark.parametrize("grey_bits", [8, 10])
def test_float_grey_modes(grey_bits, rng):
    """``grey="fixed"``: the bit-exact model's grey in 8-bit units;
    ``grey="exact"``: the same weighted sum unrounded."""
    from rtl.stream.grey_model import grey_exact, grey_model
    from rtl.stream.window_model import extract_window
    p = FixedParams(grey_bits=grey_bits)
    frame = scene(rng)
    fixed, exact = FloatTracker(p), FloatTracker(p, grey="exact")
    rgb = extract_window(frame, 70, 50, p.win_w, p.win_h)
    g = fixed._grey_window(frame, 70, 50, p.win_w, p.win_h)
    np.testing.assert_array_equal(g * (1 << (grey_bits - 8)),
                                  grey_model(rgb, p.grey_weights, grey_bits))
    e = exact._grey_window(frame, 70, 50, p.win_w, p.win_h)
    np.testing.assert_array_equal(e, grey_exact(rgb, p.grey_weights))
    assert 0 < np.abs(g - e).max() <= 0.5 / (1 << (grey_bits - 8))
    with pytest.raises(ValueError, match="grey='luma'"):
        FloatTracker(grey="luma")
    # both track the static scene
    for t in (fixed, exact):
        t.init_config = FAST
        t.init(frame, (60, 40, 30, 30))
        assert (t.step(frame).cx, t.step(frame).cy) == (75, 55)
