"""``make eval`` in small: short synthetic sequences, Car4 trimmed, bad inputs,
the underwater-ize transform and the tracker registry.

The shared data (``<repo>/../shared``) is required: without it these tests
fail with a message naming the missing path (no skip).
"""

import dataclasses
import json
import pathlib
import sys

import cv2
import numpy as np
import pytest

from sim import eval as ev
from sim.otb import OtbSequence
from sim.scenes import Scene, SceneConfig, write_otb
from sim.underwater import BETA, Underwater, UnderwaterSequence

REPO = pathlib.Path(__file__).resolve().parents[1]
OTB_DIR = REPO.parent / "shared" / "data" / "otb"
CAR4 = OTB_DIR / "Car4"
NANO_DIR = REPO.parent / "shared" / "models" / "nanotrack"
FRAMES = 30
TRACKERS = ["mosse4k-hw", "mosse4k-float", "opencv-mosse", "nanotrack"]
SYNTHETIC = ["easy_haze", "kelp_occlusion"]
BAD = ["missing", "short_gt", "corrupt", "outside"]
CHOSEN = f"{ev.DEFAULT_PSR_THRESHOLD:g}"


def require_shared():
    for p in (CAR4 / "groundtruth_rect.txt", CAR4 / "img", NANO_DIR / "backbone.onnx",
              NANO_DIR / "head.onnx"):
        if not p.exists():
            pytest.fail(f"shared evaluation data missing: {p} (the eval tests need "
                        f"<repo>/../shared/data/otb/Car4 and <repo>/../shared/models/nanotrack)")


def make_bad_inputs(root):
    """Four broken OTB folders, each with one fault."""
    root = pathlib.Path(root)
    cfg = SceneConfig("x", width=640, height=360, frames=8, seed=7,
                      attributes=("turbidity",), strength=0.5)
    folders = {}
    for name in ("short_gt", "corrupt", "outside"):
        folders[name] = write_otb(Scene(dataclasses.replace(cfg, name=name)), root)
    gt = folders["short_gt"] / "groundtruth_rect.txt"
    gt.write_text("".join(gt.read_text().splitlines(keepends=True)[:5]))
    (folders["corrupt"] / "img" / "0005.jpg").write_bytes(b"this is not a jpeg\x00" * 20)
    gt = folders["outside"] / "groundtruth_rect.txt"
    lines = gt.read_text().splitlines(keepends=True)
    gt.write_text("5000,4000,40,30\n" + "".join(lines[1:]))
    return [root / "missing"] + [folders[n] for n in ("short_gt", "corrupt", "outside")]


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    require_shared()
    tmp = tmp_path_factory.mktemp("eval")
    bad = make_bad_inputs(tmp / "bad")
    out = tmp / "out"
    argv = ["--synthetic", *SYNTHETIC, "--frames", str(FRAMES), "--width", "640",
            "--height", "360", "--sequences", str(CAR4), *map(str, bad), "--underwaterize",
            "--trackers", *TRACKERS, "mosse4k-rtl", "--out", str(out), "--jobs", "2",
            "--psr-sweep", "8", "--psr-hold", CHOSEN, "--nanotrack-dir", str(NANO_DIR),
            "--no-progress",
            "--docs", str(tmp / "docs" / "evaluation.md")]
    with pytest.MonkeyPatch.context() as mp:
        # Whatever the state of the RTL harness, show the "not built" path.
        mp.setitem(sys.modules, "sim.rtl_run", None)
        ev.main(argv)
    return out, json.loads((out / "results.json").read_text()), tmp


# -- results.json ------------------------------------------------------------

def test_results_shape(run):
    out, r, _ = run
    assert set(TRACKERS + ["mosse4k-rtl"]) == set(r["trackers"])
    good = SYNTHETIC + ["Car4", "Car4-uw"]
    for name in TRACKERS:
        t = r["trackers"][name]
        assert set(t["mean"]) >= {"precision_20", "auc", "fps"}
        assert 0 <= t["mean"]["precision_20"] <= 1 and 0 <= t["mean"]["auc"] <= 1
        assert t["mean"]["fps"] > 0
        assert set(t["sequences"]) == set(good), name
        for s in good:
            e = t["sequences"][s]
            assert set(e) >= {"precision_20", "auc", "fps", "failures", "boxes",
                              "center_error_px", "resolution"}
            n = r["sequences"][s]["frames"]
            assert n == FRAMES
            assert len(e["boxes"]) == n and all(len(b) == 4 for b in e["boxes"])
            assert len(e["center_error_px"]) == n
            assert isinstance(e["failures"], int) and 0 <= e["failures"] < n
            w, h = r["sequences"][s]["size"]
            assert e["resolution"] == f"{w}x{h}"
    for hw in ("mosse4k-hw",):
        assert r["trackers"][hw][ev.HW_FPS_KEY] == pytest.approx(60.0)
    assert ev.HW_FPS == pytest.approx(60.0)
    assert r["sequences"]["Car4-uw"]["group"] == "real-uw"
    assert "turbidity" in r["sequences"]["Car4-uw"]["attributes"]
    sweep = r["psr_sweep"]["by_threshold"]
    assert set(sweep) == {CHOSEN, "8", CHOSEN + "+hold"}    # chosen, swept, what-if
    assert sweep[CHOSEN]["run"] == "mosse4k-hw" and sweep["8"]["run"] == "mosse4k-hw@psr=8"
    assert sweep[CHOSEN + "+hold"]["hold"] and sweep["8"]["mean"]["auc"] is not None


def test_plots_and_tables_written(run):
    out, r, tmp = run
    expected = ["overall.png", "synthetic.png", "real.png", "speed.png", "attr_turbidity.png",
                "attr_occlusion.png", "attr_blur.png", "attr_colour_cast.png"]
    for f in expected:
        img = cv2.imread(str(out / f))
        assert img is not None and img.shape[0] > 100, f
    md = (out / "results.md").read_text()
    assert "| `mosse4k-hw` |" in md and "Car4-uw" in md
    doc = (tmp / "docs" / "evaluation.md").read_text()
    assert "![precision and success, all sequences](img/eval_overall.png)" in doc
    assert (tmp / "docs" / "img" / "eval_overall.png").is_file()
    # redrawing from results.json gives the same page
    again = tmp / "again"
    ev.main(["--from-results", str(out / "results.json"), "--out", str(again), "--docs",
             str(again / "evaluation.md")])
    assert (again / "evaluation.md").read_text() == doc
    assert (again / "overall.png").is_file()


# -- bad input ---------------------------------------------------------------

def test_bad_inputs_are_recorded_and_others_run(run):
    _, r, _ = run
    seqs = r["sequences"]
    expect = {"missing": ["missing", "does not exist"],
              "short_gt": ["short_gt", "groundtruth_rect.txt has 5 lines", "line 6"],
              "corrupt": ["corrupt", "0005.jpg", "unreadable", "frame 5"],
              "outside": ["outside", "line 1", "outside the 640x360 frame"]}
    for name, words in expect.items():
        for s in (name, f"{name}-uw"):
            assert not seqs[s]["evaluated"], s
            msg = " ".join(seqs[s]["errors"])
            assert f"sequence {s}:" in msg, (s, msg)
            for w in words:
                assert w in msg, (s, w, msg)
            assert any(f"sequence {s}:" in e for e in r["errors"])
            for t in TRACKERS:
                assert s not in r["trackers"][t]["sequences"]
    for s in SYNTHETIC + ["Car4", "Car4-uw"]:
        assert seqs[s]["evaluated"] and not seqs[s]["errors"], s


def test_rtl_unavailable_is_recorded(run):
    _, r, _ = run
    t = r["trackers"]["mosse4k-rtl"]
    assert t["available"] is False
    assert "mosse4k-rtl needs the RTL co-simulation (sim/rtl_run.py), not built yet" in t["error"]
    assert t["sequences"] == {} and t["mean"]["auc"] is None
    assert any("sim/rtl_run.py" in e for e in r["errors"])


def test_rtl_unavailable_message(monkeypatch):
    monkeypatch.setitem(sys.modules, "sim.rtl_run", None)
    why = ev.check_tracker("mosse4k-rtl", ev.EvalOptions())
    assert why.startswith("mosse4k-rtl needs the RTL co-simulation (sim/rtl_run.py)")
    with pytest.raises(ev.TrackerUnavailable, match="not built yet"):
        ev.build_tracker("mosse4k-rtl")


# -- metrics -----------------------------------------------------------------

def test_metric_sanity(run):
    _, r, _ = run
    hw = r["trackers"]["mosse4k-hw"]["sequences"]
    assert hw["easy_haze"]["precision_20"] >= 0.9
    for s in SYNTHETIC + ["Car4"]:
        # frame 1 is scored with the ground-truth box
        assert hw[s]["center_error_px"][0] == pytest.approx(0.0, abs=1e-9)
        gt = np.array(r["sequences"][s]["ground_truth"])
        assert hw[s]["boxes"][0] == pytest.approx(list(gt[0]))
    # MOSSE boxes keep the initial size, OpenCV's included (re-centred)
    for t in ("mosse4k-hw", "mosse4k-float", "opencv-mosse"):
        b = np.array(r["trackers"][t]["sequences"]["Car4"]["boxes"])
        assert np.allclose(b[:, 2:], b[0, 2:]), t
    assert r["trackers"]["opencv-mosse"]["sequences"]["Car4"]["precision_20"] >= 0.9


def test_unknown_tracker_is_an_argparse_error(capsys):
    with pytest.raises(SystemExit) as e:
        ev.main(["--trackers", "mosse4k-hw", "bogus", "--no-synthetic"])
    assert e.value.code == 2
    err = capsys.readouterr().err
    assert "bogus" in err
    for name in ev.TRACKERS:
        assert name in err


# -- adapters ------------------------------------------------------------------

def test_downscaled_adapter_maps_boxes_back():
    scene = Scene(SceneConfig("a", width=640, height=360, frames=6, seed=3,
                              attributes=("turbidity",), strength=0.5))
    opts = ev.EvalOptions(scales=(("opencv-csrt", 0.5),))
    ad = ev.build_tracker("opencv-csrt", opts)
    assert ad.scale == 0.5 and ad.input_key == ("bgr", 0.5)
    ad.init(scene.frame(0), scene.box(0))
    for k in range(1, 6):
        ok, box = ad.update(scene.frame(k))
        assert ok
        gx, gy, gw, gh = scene.box(k)
        # in full-resolution coordinates, not the half-size frame's
        assert abs(box[0] + box[2] / 2 - (gx + gw / 2)) < 8
        assert abs(box[2] - gw) < 0.35 * gw


def test_nanotrack_missing_weights_named(tmp_path):
    why = ev.check_tracker("nanotrack", ev.EvalOptions(nanotrack_dir=str(tmp_path)))
    assert str(tmp_path / "backbone.onnx") in why and str(tmp_path / "head.onnx") in why
    with pytest.raises(ev.TrackerUnavailable, match="backbone.onnx"):
        ev.build_tracker("nanotrack", ev.EvalOptions(nanotrack_dir=str(tmp_path)))


# -- the underwater-ize transform ----------------------------------------------

def test_underwaterize_deterministic_and_keeps_gt():
    require_shared()
    base = OtbSequence(CAR4, max_frames=6)
    a = UnderwaterSequence(base)
    b = UnderwaterSequence(OtbSequence(CAR4, max_frames=6))
    assert a.name == "Car4-uw"
    assert np.array_equal(a.boxes(), base.boxes())
    assert a.box(3) == base.box(3)
    for k in (4, 0, 4):
        assert a.frame(k).tobytes() == b.frame(k).tobytes()
    assert not np.array_equal(a.frame(1), a.frame(2))          # snow and blur move
    c = UnderwaterSequence(base, seed=a.transform.seed + 1)
    assert not np.array_equal(a.frame(1), c.frame(1))
    assert set(a.attributes) >= {"turbidity", "colour_cast", "blur", "marine_snow"}


def test_underwaterize_red_attenuated_most():
    require_shared()
    base = OtbSequence(CAR4, max_frames=2)
    f = base.frame(1)
    out = UnderwaterSequence(base).frame(1)
    gain = out.reshape(-1, 3).mean(0) / np.maximum(f.reshape(-1, 3).mean(0), 1)
    assert gain[0] < gain[2]
    # turbidity alone: transmission red < green < blue, and a grey frame
    # comes out with less red than blue
    uw = Underwater(320, 240, seed=1, attributes=("turbidity",))
    t = uw.transmission()
    assert t[0] < t[1] < t[2] < 1
    assert BETA[0] > BETA[1] > BETA[2]
    grey = np.full((240, 320, 3), 200, np.uint8)
    o = uw.apply(grey, 0).reshape(-1, 3).mean(0)
    assert o[0] < o[2]
    # strength 0 is the identity
    ident = Underwater(320, 240, seed=1, strength=0.0)
    assert np.array_equal(ident.apply(grey, 3), grey)


def test_underwater_rejects_bad_arguments():
    with pytest.raises(ValueError, match="strength"):
        Underwater(64, 64, strength=3.0)
    with pytest.raises(ValueError, match="unknown attributes"):
        Underwater(64, 64, attributes=("fog",))
    with pytest.raises(ValueError, match="frame must be"):
        Underwater(64, 64).apply(np.zeros((32, 64, 3), np.uint8), 0)
