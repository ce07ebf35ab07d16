# SPDX-License-Identifier: BSD-2-Clause
"""Synthetic underwater scenes: determinism, ground truth, degradations, OTB output."""

import dataclasses
import json

import cv2
import numpy as np
import pytest

from sim.scenes import (ATTRIBUTES, DEFAULT_SEQUENCE, SUITE, Scene, SceneConfig, easy_suite,
                        get_scene, main, write_otb)

W, H, N = 640, 360, 60


def small(name="t", **kw):
    kw = {"width": W, "height": H, "frames": N, **kw}
    return Scene(SceneConfig(name, **kw))


def small_suite(name, **kw):
    return get_scene(name, **{"width": W, "height": H, "frames": N, **kw})


def without(scene, **kw):
    return Scene(dataclasses.replace(scene.config, **kw))


def centres(scene):
    b = scene.boxes()
    return b[:, :2] + b[:, 2:] / 2


# -- determinism -------------------------------------------------------------

def test_same_config_same_bytes_any_order():
    cfg = dataclasses.replace(SUITE["mixed_hard"], width=W, height=H, frames=N)
    a, b = Scene(cfg), Scene(cfg)
    order_a = {k: a.frame(k) for k in (0, 31, 7, 59)}
    order_b = {k: b.frame(k) for k in (59, 7, 31, 0)}
    for k in order_a:
        assert order_a[k].tobytes() == order_b[k].tobytes(), k
    # a repeat on the same scene, after other frames, is identical too
    assert a.frame(31).tobytes() == order_a[31].tobytes()
    assert np.array_equal(a.boxes(), b.boxes())
    assert [a.occlusion(k) for k in range(N)] == [b.occlusion(k) for k in range(N)]


def test_different_seed_different_frames():
    a = small(seed=1, attributes=("turbidity", "marine_snow"))
    b = small(seed=2, attributes=("turbidity", "marine_snow"))
    assert not np.array_equal(a.frame(0), b.frame(0))
    assert not np.array_equal(a.boxes(), b.boxes())


def test_short_sequence_is_a_prefix():
    # without timed events (occlusion, distractors) fewer frames cut the same video
    full = small_suite(DEFAULT_SEQUENCE, frames=150)
    short = small_suite(DEFAULT_SEQUENCE, frames=12)
    assert np.array_equal(short.boxes(), full.boxes()[:12])
    for k in (0, 11):
        assert np.array_equal(short.frame(k), full.frame(k))


def test_iteration_matches_frame_and_box():
    sc = small(frames=4, attributes=("caustics",))
    items = list(sc)
    assert len(items) == len(sc) == 4
    for k, (f, box) in enumerate(items):
        assert np.array_equal(f, sc.frame(k))
        assert box == sc.box(k)


# -- shapes and ground truth -------------------------------------------------

def test_frame_and_box_shapes():
    sc = small(attributes=ATTRIBUTES)
    f = sc.frame(3)
    assert f.dtype == np.uint8 and f.shape == (H, W, 3)
    b = sc.boxes()
    assert b.shape == (N, 4) and b.dtype == np.float64
    assert all(isinstance(v, float) for v in sc.box(3))
    x, y, w, h = sc.box(3)
    assert sc.centre(3) == pytest.approx((x + w / 2, y + h / 2))
    assert np.array_equal(sc.frame(-1), sc.frame(N - 1))


@pytest.mark.parametrize("name", sorted(SUITE))
def test_speed_bound_and_margin(name):
    sc = small_suite(name)
    c = centres(sc)
    shake = np.array([sc.shake(k) for k in range(len(sc))], float)
    vmax = sc.config.max_speed
    # target motion alone (shake removed) obeys the bound ...
    assert np.linalg.norm(np.diff(c - shake, axis=0), axis=1).max() <= vmax + 1e-9
    # ... and the image motion exceeds it by at most the shake step
    allow = np.linalg.norm(np.diff(shake, axis=0), axis=1).max() if "camera_shake" in \
        sc.attributes else 0.0
    assert np.linalg.norm(np.diff(c, axis=0), axis=1).max() <= vmax + allow + 1e-9
    b = sc.boxes()
    assert b[:, 0].min() >= 90 and b[:, 1].min() >= 90
    assert (b[:, 0] + b[:, 2]).max() <= W - 90 and (b[:, 1] + b[:, 3]).max() <= H - 90
    assert np.all(b[:, 2] > 0.8 * sc.config.target_size)


def test_target_visible_at_ground_truth():
    for cfg in easy_suite(W, H, 20) + [dataclasses.replace(SUITE[DEFAULT_SEQUENCE], width=W,
                                                           height=H, frames=20)]:
        sc = Scene(cfg)
        bare = without(sc, render_target=False)
        assert np.array_equal(sc.boxes(), bare.boxes())     # ground truth does not change
        for k in (0, 9, 19):
            d = np.abs(sc.frame(k).astype(np.int16) - bare.frame(k)).sum(2).astype(float)
            x, y, w, h = sc.box(k)
            pad = 8      # soft edge, sprite and camera motion blur
            x0, y0 = int(x) - pad, int(y) - pad
            x1, y1 = int(np.ceil(x + w)) + pad, int(np.ceil(y + h)) + pad
            inside = d[y0:y1, x0:x1]
            assert inside.sum() >= 0.97 * d.sum(), (cfg.name, k)
            core = d[int(y + h / 4):int(y + 3 * h / 4), int(x + w / 4):int(x + 3 * w / 4)]
            assert core.mean() > 15, (cfg.name, k, core.mean())


def test_gt_follows_camera_shake():
    sc = small(seed=4, attributes=("camera_shake",), strength=2.0, render_target=False)
    shakes = np.array([sc.shake(k) for k in range(N)])
    assert np.abs(shakes).max() >= 2
    k = int(np.argmax(np.abs(shakes - shakes[0]).sum(1)))
    (dx, dy) = shakes[k] - shakes[0]
    f0, fk = sc.frame(0).astype(int), sc.frame(k).astype(int)
    a = f0[40:-40, 40:-40]
    aligned = fk[40 + dy:H - 40 + dy, 40 + dx:W - 40 + dx]
    assert np.abs(aligned - a).mean() < 0.5 * np.abs(fk[40:-40, 40:-40] - a).mean()
    # the rendered target sits on its box, shake included: centroid of the
    # target's footprint against the box centre
    tgt = small(seed=4, attributes=("camera_shake",), strength=2.0)
    for k in range(0, N, 7):
        d = np.abs(tgt.frame(k).astype(int) - sc.frame(k)).sum(2) > 0
        ys, xs = np.nonzero(d)
        cx, cy = tgt.centre(k)
        assert abs((xs.min() + xs.max() + 1) / 2 - cx) < 1.0, k
        assert abs((ys.min() + ys.max() + 1) / 2 - cy) < 1.0, k


# -- suite -------------------------------------------------------------------

def test_suite_coverage():
    assert DEFAULT_SEQUENCE in SUITE and len(SUITE) >= 12
    for a in ATTRIBUTES:
        assert sum(a in c.attributes for c in SUITE.values()) >= 2, a
    for name, c in SUITE.items():
        assert c.name == name and c.frames == 150
        assert (c.width, c.height) == (3840, 2160)
        assert c.max_speed <= 6
    d = SUITE[DEFAULT_SEQUENCE]
    assert "occlusion" not in d.attributes and "distractors" not in d.attributes
    assert len({c.seed for c in SUITE.values()}) == len(SUITE)


def test_easy_suite():
    cfgs = easy_suite()
    assert len(cfgs) >= 4
    assert len({c.seed for c in cfgs}) == len(cfgs)
    for c in cfgs:
        assert (c.width, c.height, c.frames) == (640, 360, 60)
        assert 0.3 <= c.strength <= 0.7 and 1 <= len(c.attributes) <= 4
        assert "occlusion" not in c.attributes
    assert all(c.frames == 10 for c in easy_suite(frames=10))


def test_get_scene_overrides():
    sc = get_scene("snowstorm", width=np.int64(W), height=H, frames=5, seed=77)
    assert type(sc.config.width) is int and json.dumps(sc.config.as_dict())
    assert (sc.config.width, sc.config.frames, sc.config.seed) == (W, 5, 77)
    assert sc.attributes == SUITE["snowstorm"].attributes
    assert sc.frame(4).shape == (H, W, 3)


# -- degradations --------------------------------------------------------------

def test_turbidity_attenuates_red_most():
    for water in ("green", "blue"):
        clear = small(seed=5, attributes=(), water=water)
        hazy = small(seed=5, attributes=("turbidity",), water=water)
        m0 = clear.frame(10).reshape(-1, 3).mean(0)
        m1 = hazy.frame(10).reshape(-1, 3).mean(0)
        ratio = m1 / m0
        assert ratio[0] < ratio[1] and ratio[0] < ratio[2], (water, ratio)
        assert ratio[0] < 0.9
        # haze also flattens contrast
        assert hazy.frame(10).std() < clear.frame(10).std()


def test_haze_grows_with_strength_and_depth():
    reds = []
    for st in (0.5, 1.0, 2.0):
        f = small(seed=5, attributes=("turbidity",), strength=st).frame(0)
        reds.append(f[..., 0].mean())
    assert reds[0] > reds[1] > reds[2]
    f = small(seed=5, attributes=("turbidity",), strength=2.0).frame(0)
    # farther at the top: the top rows are closer to the backscatter colour
    assert f[:40, :, 0].mean() < f[-40:, :, 0].mean()


def test_colour_cast_and_low_contrast():
    base = small(seed=6, attributes=()).frame(0).reshape(-1, 3).astype(float)
    cast = small(seed=6, attributes=("colour_cast",)).frame(0).reshape(-1, 3).astype(float)
    assert cast[:, 0].mean() < 0.85 * base[:, 0].mean()                 # red suppressed
    assert cast[:, 1].mean() / cast[:, 0].mean() > 1.2 * base[:, 1].mean() / base[:, 0].mean()
    low = small(seed=6, attributes=("low_contrast",)).frame(0).reshape(-1, 3).astype(float)
    assert (low.std(0) < 0.75 * base.std(0)).all()
    assert np.allclose(low.mean(0), base.mean(0), atol=6)


def test_blur_removes_detail():
    def sharpness(f):
        return cv2.Laplacian(cv2.cvtColor(f, cv2.COLOR_RGB2GRAY), cv2.CV_32F).var()
    a = small(seed=7, attributes=()).frame(5)
    b = small(seed=7, attributes=("blur",)).frame(5)
    assert sharpness(b) < 0.8 * sharpness(a)


def test_marine_snow_adds_bright_particles():
    a = small(seed=8, attributes=()).frame(5).astype(int)
    sn = small(seed=8, attributes=("marine_snow",), strength=2.0)
    b = sn.frame(5).astype(int)
    d = (b - a).sum(2)
    assert (d > 30).sum() > 50 and (d < -30).sum() == 0
    n_blobs, _ = cv2.connectedComponents((d > 30).astype(np.uint8))
    assert n_blobs > 20
    # particles drift: consecutive frames differ in the snow layer
    assert not np.array_equal(sn.frame(5), sn.frame(6))


def test_caustics_flicker():
    calm = small(seed=9, attributes=(), frames=40)
    ca = small(seed=9, attributes=("caustics",), strength=1.5, frames=40)
    m0 = [calm.frame(k).mean() for k in range(0, 40, 4)]
    m1 = [ca.frame(k).mean() for k in range(0, 40, 4)]
    assert np.std(m1) > 3 * np.std(m0) and np.std(m1) > 1.0
    # the light pattern moves across the seabed
    d = np.abs(ca.frame(0).astype(int) - ca.frame(8)).mean()
    assert d > 3 * np.abs(calm.frame(0).astype(int) - calm.frame(8)).mean()


def test_occlusion_episodes():
    sc = small_suite("kelp_occlusion")
    occ = np.array([sc.occlusion(k) for k in range(N)])
    assert ((occ >= 0.95).sum()) >= 2
    assert ((occ >= 0.2) & (occ <= 0.8)).sum() >= 2
    assert (occ == 0).sum() > N / 2
    assert occ.min() >= 0 and occ.max() <= 1
    # fully hidden: the rendered frame does not show the target at all
    k = int(np.argmax(occ))
    bare = without(sc, render_target=False)
    assert occ[k] >= 0.999 and np.array_equal(sc.frame(k), bare.frame(k))
    # ground truth is the true box during occlusion: same as without occluders
    no_occ = without(sc, attributes=tuple(a for a in sc.attributes if a != "occlusion"))
    assert np.array_equal(sc.boxes(), no_occ.boxes())
    assert all(no_occ.occlusion(k) == 0 for k in range(N))


def test_long_occlusion_sequence_full_episode():
    sc = small_suite("rock_pass", frames=150)
    occ = np.array([sc.occlusion(k) for k in range(150)])
    full = occ >= 0.99
    assert 5 <= full.sum() <= 10
    assert ((occ >= 0.2) & (occ <= 0.8)).sum() >= 4


def test_distractors_cross_near_target():
    sc = small_suite("school_distractors")
    d = sc.distractor_centres()
    assert d.shape == (SUITE["school_distractors"].n_distractors, N, 2)
    dist = np.linalg.norm(d - centres(sc)[None], axis=2)
    w = sc.boxes()[:, 2].mean()
    assert (dist.min(1) < 1.5 * w).all()
    assert small(attributes=()).distractor_centres().shape == (0, N, 2)


def test_distractors_look_like_the_target():
    sc = small_suite("school_distractors", attributes=("distractors",))
    bare = without(sc, render_target=False)
    plain = without(sc, attributes=(), render_target=False)
    k = 0
    diff = np.abs(bare.frame(k).astype(int) - plain.frame(k)).sum(2) > 30
    tgt = np.abs(sc.frame(k).astype(int) - bare.frame(k)).sum(2) > 30
    n_lab, labels = cv2.connectedComponents(diff.astype(np.uint8))
    areas = [(labels == i).sum() for i in range(1, n_lab)]
    areas = [a for a in areas if a > 50]           # distractors inside the frame
    assert areas, "no distractor visible in frame 0"
    assert all(0.6 * tgt.sum() < a < 1.6 * tgt.sum() for a in areas), (areas, tgt.sum())


# -- output --------------------------------------------------------------------

def test_write_otb_round_trip(tmp_path):
    sc = small("rt", frames=5, seed=3, attributes=("turbidity", "occlusion"))
    calls = []
    folder = write_otb(sc, tmp_path, jpeg_quality=90, progress=calls.append)
    assert folder == tmp_path / "rt" and len(calls) == 5
    imgs = sorted((folder / "img").glob("*.jpg"))
    assert [p.name for p in imgs] == [f"{k:04d}.jpg" for k in range(1, 6)]
    for k, p in enumerate(imgs):
        im = cv2.imread(str(p))
        assert im.shape == (H, W, 3)
        # written as BGR: back to RGB it is close to the frame
        assert np.abs(im[..., ::-1].astype(int) - sc.frame(k)).mean() < 4
    gt = np.loadtxt(folder / "groundtruth_rect.txt", delimiter=",", ndmin=2)
    assert gt.shape == (5, 4)
    assert np.abs(gt - sc.boxes()).max() <= 0.005 + 1e-9
    assert (folder / "attributes.txt").read_text().split() == ["turbidity", "occlusion"]
    meta = json.loads((folder / "meta.json").read_text())
    assert SceneConfig(**{**meta, "attributes": tuple(meta["attributes"])}) == sc.config
    occ = np.loadtxt(folder / "occlusion.txt")
    assert np.allclose(occ, [sc.occlusion(k) for k in range(5)], atol=1e-4)


def test_main_writes_named_sequences(tmp_path, capsys):
    out = main(["--out", str(tmp_path), "--names", "reef_haze", "shaky_cam", "--frames", "2",
                "--width", "320", "--height", "240"])
    assert [p.name for p in out] == ["reef_haze", "shaky_cam"]
    for p in out:
        assert len(list((p / "img").glob("*.jpg"))) == 2
        assert cv2.imread(str(p / "img" / "0001.jpg")).shape == (240, 320, 3)
    with pytest.raises(SystemExit):
        main(["--out", str(tmp_path), "--names", "nope"])
    assert "nope" in capsys.readouterr().err


def test_4k_frame():
    sc = get_scene(DEFAULT_SEQUENCE, frames=3)
    f = sc.frame(2)
    assert f.shape == (2160, 3840, 3) and f.dtype == np.uint8
    assert sc.boxes().shape == (3, 4)


# -- bad input -------------------------------------------------------------------

@pytest.mark.parametrize("kw, exc, match", [
    (dict(width=-4), ValueError, "-4"),
    (dict(width=0), ValueError, "0x"),
    (dict(width=642), ValueError, "642"),
    (dict(width=640.0), TypeError, "640.0"),
    (dict(height=True), TypeError, "True"),
    (dict(frames=0), ValueError, "frames 0"),
    (dict(target_size=4), ValueError, "target_size 4"),
    (dict(target_size=201), ValueError, "target_size 201"),
    (dict(target_size=100), ValueError, "target_size 100 is too big"),
    (dict(strength=2.5), ValueError, "strength 2.5"),
    (dict(strength=-0.1), ValueError, "strength -0.1"),
    (dict(strength=float("nan")), TypeError, "nan"),
    (dict(max_speed=-1.0), ValueError, "max_speed -1.0"),
    (dict(attributes=("turbidity", "fog")), ValueError, "fog"),
    (dict(attributes="blur"), TypeError, "blur"),
    (dict(seed=-1), ValueError, "seed -1"),
    (dict(water="brown"), ValueError, "brown"),
    (dict(n_distractors=4), ValueError, "n_distractors 4"),
])
def test_bad_config(kw, exc, match):
    with pytest.raises(exc, match=match):
        Scene(SceneConfig("bad", **{"width": W, "height": H, **kw}))


def test_bad_index_and_names():
    sc = small(frames=5)
    for k in (5, -6, 100):
        with pytest.raises(IndexError, match=str(k)):
            sc.frame(k)
        with pytest.raises(IndexError, match=str(k)):
            sc.box(k)
    with pytest.raises(TypeError, match="1.5"):
        sc.occlusion(1.5)
    with pytest.raises(ValueError, match="nope.*reef_haze"):
        get_scene("nope")
    with pytest.raises(ValueError, match="colour"):
        get_scene(DEFAULT_SEQUENCE, colour=1)
    with pytest.raises(TypeError, match="SceneConfig"):
        Scene({"name": "x"})
