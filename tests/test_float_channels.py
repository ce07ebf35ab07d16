# SPDX-License-Identifier: BSD-2-Clause
"""The float reference's feature channels (``FloatTracker(channels=...)``):
one channel is the tracker as it was, two (grey and gradient magnitude)
track an easy scene, bad values are refused, and the gradient feature, its
initialisation and the multi-channel response are what they say."""

import dataclasses

import numpy as np
import pytest

from rtl.spec.params import FixedParams
from sim.eval.registry import TRACKERS, build_tracker
from sim.metrics import evaluate
from sim.scenes import Scene, easy_suite
from sw_ps.float_ref import (fft_scaled, gradient_magnitude, preprocess_float,
                             response_channels, response_float)
from sw_ps.float_tracker import FloatTracker
from sw_ps.init import InitConfig, init_from_features, init_from_grey

#: The eval's settings (sim.eval.protocol.TRACKER_SETTINGS), so that the
#: scale search and the occlusion hold are exercised too.
SETTINGS = dict(psr_threshold=4.0, coast_threshold=8.0, scale_step=20, scale_margin=1.0)
#: An easy suite scene, small and short enough to run in seconds.
EASY = easy_suite()[0]
FAST = InitConfig(n_samples=4)


def _track(cfg, **kw):
    """Centres and PSRs of a FloatTracker(**kw) on scene ``cfg``, and the scene."""
    scene = Scene(cfg)
    t = FloatTracker(**kw).init(scene.frame(0), scene.box(0))
    boxes, psrs = [scene.box(0)], []
    for k in range(1, len(scene)):
        boxes.append(t.update(scene.frame(k))[1])
        psrs.append(t.last.psr)
    return scene, np.array(boxes), psrs


def test_one_channel_is_the_default():
    cfg = dataclasses.replace(EASY, frames=20)
    _, default, psr_d = _track(cfg, **SETTINGS)
    _, one, psr_1 = _track(cfg, channels=1, **SETTINGS)
    assert np.array_equal(default, one)
    assert psr_d == psr_1


def test_two_channels_track_an_easy_scene():
    scene, boxes, _ = _track(EASY, channels=2, **SETTINGS)
    ev = evaluate(boxes, scene.boxes())
    assert ev["precision_20"] >= 0.9, ev["precision_20"]


def test_two_channel_filter_state():
    scene = Scene(dataclasses.replace(EASY, frames=3))
    p = FixedParams()
    t = FloatTracker(channels=2, init_config=FAST).init(scene.frame(0), scene.box(0))
    assert t.a.shape == t.hc.shape == (2, p.win_h, p.win_w)
    assert t.b.shape == (p.win_h, p.win_w)
    r = t.step(scene.frame(1))
    assert r.updated and np.all(np.isfinite(r.response))


@pytest.mark.parametrize("fill", [0, 255])
def test_two_channels_on_a_constant_frame(fill):
    # a flat window has a zero gradient: its channel must give zeros, not NaN
    frame = np.full((100, 100, 3), fill, np.uint8)
    t = FloatTracker(channels=2, init_config=FAST).init(frame, (40, 40, 20, 20))
    for _ in range(2):
        r = t.step(frame)
        assert (r.cx, r.cy) == (50, 50)
        assert np.all(np.isfinite(r.response)) and np.isfinite(r.psr)


@pytest.mark.parametrize("bad, err", [(0, ValueError), (3, ValueError), (-1, ValueError),
                                      (2.0, TypeError), ("2", TypeError), (True, TypeError),
                                      (None, TypeError)])
def test_bad_channels_raise(bad, err):
    with pytest.raises(err, match="channels="):
        FloatTracker(channels=bad)


def test_numpy_int_channels_accepted():
    assert FloatTracker(channels=np.int64(2)).channels == 2


def test_gradient_magnitude_against_direct_sums():
    rng = np.random.default_rng(7)
    x = rng.uniform(0, 255, (5, 7))
    h, w = x.shape
    want = np.empty_like(x)
    for i in range(h):
        for j in range(w):
            # central differences with the edge replicated (indices clamped)
            gx = (x[i, min(j + 1, w - 1)] - x[i, max(j - 1, 0)]) / 2
            gy = (x[min(i + 1, h - 1), j] - x[max(i - 1, 0), j]) / 2
            want[i, j] = abs(gx) + abs(gy)
    got = gradient_magnitude(x)
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)
    # the interior is numpy's own central difference
    gy, gx = np.gradient(x)
    np.testing.assert_allclose(got[1:-1, 1:-1], (np.abs(gx) + np.abs(gy))[1:-1, 1:-1],
                               rtol=0, atol=1e-12)


def test_gradient_of_a_ramp_is_constant():
    x = np.add.outer(3.0 * np.arange(6), 2.0 * np.arange(8))
    g = gradient_magnitude(x)
    assert np.all(g[1:-1, 1:-1] == 5.0)
    # a replicated edge halves the difference across it
    assert g[0, 0] == 2.5 and g[0, 3] == 3.5 and g[2, 0] == 4.0


def test_feature_init_channels_share_one_b():
    """init_from_features with the same channel twice: each A_c is
    init_from_grey's A, the one B twice its B (B sums the channels)."""
    p = FixedParams()
    rng = np.random.default_rng(11)
    patch = rng.uniform(0, 255, (p.patch_h, p.patch_w))
    cfg = InitConfig(n_samples=6, seed=3)
    a1, b1 = init_from_grey(patch, p, cfg)
    a, b = init_from_features(patch, lambda w: np.stack([preprocess_float(w, p)] * 2), p, cfg)
    assert a.shape == (2, p.win_h, p.win_w) and b.shape == b1.shape
    np.testing.assert_allclose(a[0], a1, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(a[1], a1, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(b, 2 * b1, rtol=1e-12, atol=1e-15)


def test_response_channels_is_the_sum_of_the_responses():
    p = FixedParams()
    rng = np.random.default_rng(5)
    x = rng.standard_normal((2, p.win_h, p.win_w))
    f = fft_scaled(x, p)
    hc = fft_scaled(rng.standard_normal((2, p.win_h, p.win_w)), p)
    want = response_float(f[0], hc[0], p) + response_float(f[1], hc[1], p)
    np.testing.assert_allclose(response_channels(f, hc, p), want, rtol=0, atol=1e-12)


def test_registry_grad_tracker():
    spec = TRACKERS["mosse4k-float-grad"]
    assert not spec.default and not spec.hardware
    ad, ref = build_tracker("mosse4k-float-grad"), build_tracker("mosse4k-float")
    assert ad.tracker.channels == 2 and ref.tracker.channels == 1
    for k in ("psr_threshold", "coast_threshold", "scale_step", "scale_margin", "grey"):
        assert getattr(ad.tracker, k) == getattr(ref.tracker, k), k
