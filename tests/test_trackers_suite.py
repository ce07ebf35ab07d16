# SPDX-License-Identifier: BSD-2-Clause
"""Both trackers on the easy synthetic suite, at both grey widths: the float
reference tracks, and the bit-exact model stays within a pixel of it."""

import numpy as np
import pytest

from rtl.spec.params import FixedParams
from sim.metrics import evaluate
from sim.model import FixedTracker
from sim.scenes import Scene, easy_suite
from sw_ps.float_tracker import FloatTracker

CONFIGS = easy_suite()


def run_pair(cfg, params=None):
    scene = Scene(cfg)
    f0 = scene.frame(0)
    fl = FloatTracker(params).init(f0, scene.box(0))
    fx = FixedTracker(params).init(f0, scene.box(0))
    pf, px = [scene.box(0)], [scene.box(0)]
    for k in range(1, len(scene)):
        frame = scene.frame(k)
        pf.append(fl.update(frame)[1])
        px.append(fx.update(frame)[1])
    return scene, np.array(pf), np.array(px)


def test_suite_has_several_sequences():
    assert len(CONFIGS) >= 4
    assert len({c.seed for c in CONFIGS}) == len(CONFIGS)


@pytest.mark.parametrize("grey_bits", [8, 10])
@pytest.mark.parametrize("cfg", CONFIGS, ids=[c.name for c in CONFIGS])
def test_float_tracks_and_fixed_follows(cfg, grey_bits):
    scene, pf, px = run_pair(cfg, FixedParams(grey_bits=grey_bits))
    gt = scene.boxes()
    ev_f = evaluate(pf, gt)
    ev_x = evaluate(px, gt)
    assert ev_f["precision_20"] >= 0.9, (cfg.name, ev_f["precision_20"])
    assert ev_x["precision_20"] >= 0.9, (cfg.name, ev_x["precision_20"])
    cf = pf[:, :2] + pf[:, 2:] / 2
    cx = px[:, :2] + px[:, 2:] / 2
    within = np.max(np.abs(cf - cx), axis=1) <= 1.0
    assert within.mean() >= 0.95, (cfg.name, within.mean())
