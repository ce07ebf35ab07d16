# SPDX-License-Identifier: BSD-2-Clause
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
from sim.eval import registry
from sim.otb import OtbSequence
from sim.scenes import SUITE, Scene, SceneConfig, write_otb
from sim.underwater import BETA, Underwater, UnderwaterSequence

REPO = pathlib.Path(__file__).resolve().parents[1]
OTB_DIR = REPO.parent / "shared" / "data" / "otb"
CAR4 = OTB_DIR / "Car4"
NANO_DIR = REPO.parent / "shared" / "models" / "nanotrack"
FRAMES = 30
TRACKERS = ["mosse4k-hw", "mosse4k-hw-noscale", "mosse4k-float", "opencv-mosse", "nanotrack"]
SYNTHETIC = ["easy_haze", "kelp_occlusion"]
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
            "--psr-sweep", "8", "--psr-hold", CHOSEN, "--coast-sweep", "6", "--margin-sweep", "2",
            "--nanotrack-dir", str(NANO_DIR),
            "--no-progress",
            "--docs", str(tmp / "docs" / "evaluation.md")]
    with pytest.MonkeyPatch.context() as mp:
        # sim/cosim/rtl_run.py exists now; hide it to show the unavailable path (and
        # so that no RTL check builds or runs the RTL here).
        mp.setitem(sys.modules, "sim.cosim.rtl_run", None)
        ev.main(argv)
    return out, json.loads((out / "results.json").read_text()), tmp


# -- results.json ------------------------------------------------------------

def test_results_shape(run):
    out, r, _ = run
    assert set(TRACKERS + ["mosse4k-rtl", "mosse4k-hw@coast=6", "mosse4k-hw@margin=2"]) == \
        set(r["trackers"])
    assert r["trackers"]["mosse4k-hw@coast=6"]["description"].endswith("(coast sweep)")
    assert r["trackers"]["mosse4k-hw@margin=2"]["description"].endswith("(margin sweep)")
    assert r["run"]["coast_threshold"] == ev.DEFAULT_COAST_THRESHOLD
    assert (r["run"]["scale_step"], r["run"]["scale_margin"]) == (ev.DEFAULT_SCALE_STEP,
                                                                 ev.DEFAULT_SCALE_MARGIN)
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
    _, r, tmp = run
    t = r["trackers"]["mosse4k-rtl"]
    assert t["available"] is False
    assert "mosse4k-rtl needs the RTL co-simulation (sim/cosim/rtl_run.py), not built yet" in t["error"]
    assert t["sequences"] == {} and t["mean"]["auc"] is None
    assert any("sim/cosim/rtl_run.py" in e for e in r["errors"])
    # the RTL check was requested (the defaults) but nothing of it ran
    chk = r["rtl_check"]
    assert chk["status"] == t["error"] and chk["sequences"] == {}
    assert chk["requested"] == list(ev.DEFAULT_RTL_SEQUENCES)
    assert not any("[:" in s for s in r["sequences"])     # no check sequence among the scored
    doc = (tmp / "docs" / "evaluation.md").read_text()
    assert "`mosse4k-rtl` did not run: mosse4k-rtl needs the RTL co-simulation" in doc


def test_rtl_unavailable_message(monkeypatch):
    monkeypatch.setitem(sys.modules, "sim.cosim.rtl_run", None)
    why = ev.check_tracker("mosse4k-rtl", ev.EvalOptions())
    assert why.startswith("mosse4k-rtl needs the RTL co-simulation (sim/cosim/rtl_run.py)")
    with pytest.raises(ev.TrackerUnavailable, match="not built yet"):
        ev.build_tracker("mosse4k-rtl")


def test_rtl_without_verilator_is_unavailable(monkeypatch):
    import rtl.flow.simulators as harness
    monkeypatch.setattr(harness, "have_simulator", lambda sim: False)
    why = ev.check_tracker("mosse4k-rtl", ev.EvalOptions())
    assert why.startswith("mosse4k-rtl: Verilator is not installed")


def test_rtl_sequence_names():
    assert ev.parse_rtl_item("Car4[:40]") == ("Car4", 40)
    assert ev.parse_rtl_item("Car4:12") == ("Car4", 12)
    assert ev.parse_rtl_item("Jogging-1", 7) == ("Jogging-1", 7)
    with pytest.raises(ValueError, match="at least 2 frames"):
        ev.parse_rtl_item("Car4[:1]")
    specs, errors = ev.resolve_rtl_sequences(["Car4[:40]", "Car4-uw:5", "reef_haze[:8]",
                                              "nope"], otb_paths=[CAR4])
    assert [s.name for s in specs] == ["Car4[:40]", "Car4-uw[:5]", "reef_haze[:8]"]
    assert [s.kind for s in specs] == ["otb", "otb-uw", "synthetic"]
    assert specs[2].max_frames == 8 and specs[2].config == SUITE["reef_haze"]
    assert specs[2].expected_frames() == 8
    assert errors == [("nope[:40]", errors[0][1])] and "no sequence 'nope'" in errors[0][1]
    # cut from the whole sequence: the same frames as the evaluated one's
    seq = specs[2].open()
    assert len(seq) == 8 and len(seq.boxes()) == 8
    assert np.array_equal(seq.boxes(), Scene(SUITE["reef_haze"]).boxes()[:8])


# -- the RTL check with a stand-in for the RTL -----------------------------------

class FakeRtl:
    """RtlTracker's interface over the bit-exact model. On 360x240 frames
    (Car4) it reports a wrong PSR on its 2nd update and a box 1 px off on its
    3rd; it records every instance it closes."""

    closed = []
    fail_init = False
    fail_update_at = None

    def __init__(self, params=None, *, psr_threshold=0.0, coast_threshold=0.0, scale_step=0,
                 scale_margin=0.0, simulator="verilator"):
        from sim.model import FixedTracker
        self.model = FixedTracker(psr_threshold=psr_threshold, coast_threshold=coast_threshold,
                                  scale_step=scale_step, scale_margin=scale_margin)
        self.k = 0
        self.last = None
        self.closes = 0

    def init(self, frame, box):
        if self.fail_init:
            raise RuntimeError("the RTL co-simulation ended (exit 1)")
        self.model.init(frame, box)
        self.wrong = frame.shape[1] == 360
        self.pos, self.size = self.model.pos, self.model.size
        return self

    def update(self, frame):
        self.k += 1
        if self.k == self.fail_update_at:
            raise TimeoutError("no result_2.json from the RTL")
        ok, box = self.model.update(frame)
        m = self.model.last
        psr = m.psr + (1 if self.wrong and self.k == 2 else 0)
        if self.wrong and self.k == 3:
            box = (box[0] + 1.0, box[1], box[2], box[3])
        self.pos = self.model.pos
        self.last = type("Step", (), dict(psr=psr, updated=m.updated, peak=m.peak,
                                          cycles=200_000 + self.k))()
        return ok, box

    def close(self):
        self.closes += 1
        FakeRtl.closed.append(self)


@pytest.fixture
def fake_rtl(monkeypatch):
    FakeRtl.closed = []
    # The builders look the class up in the registry module, so patch it there.
    monkeypatch.setattr(registry, "_rtl_class", lambda: FakeRtl)
    monkeypatch.setattr(FakeRtl, "fail_init", False)
    monkeypatch.setattr(FakeRtl, "fail_update_at", None)
    return FakeRtl


def test_rtl_merge_counts_mismatches_and_closes(run, fake_rtl):
    out, before, tmp = run
    merged = tmp / "merged"
    r = ev.main(["--from-results", str(out / "results.json"), "--rtl-merge",
                 "--rtl-sequences", "Car4[:6]", "kelp_occlusion:4", "nope",
                 "--jobs", "1", "--no-progress", "--out", str(merged),
                 "--docs", str(merged / "docs" / "evaluation.md")])
    assert len(fake_rtl.closed) == 2 and all(f.closes == 1 for f in fake_rtl.closed)
    t = r["trackers"]["mosse4k-rtl"]
    assert t["available"] and t["check_only"]
    assert set(t["sequences"]) == {"Car4[:6]", "kelp_occlusion[:4]"}
    assert t[ev.HW_FPS_KEY] == pytest.approx(60.0) and t["sim_fps"] > 0
    chk = r["rtl_check"]
    car, kelp = chk["sequences"]["Car4[:6]"], chk["sequences"]["kelp_occlusion[:4]"]
    assert car["compared_frames"] == 5 and kelp["compared_frames"] == 3
    assert (car["rtl_model_position_mismatches"], car["rtl_model_psr_mismatches"],
            car["rtl_model_update_mismatches"]) == (1, 1, 0)
    assert car["first_mismatch_frame"] == 3 and car["max_position_diff_px"] == pytest.approx(1)
    assert (kelp["rtl_model_position_mismatches"], kelp["rtl_model_psr_mismatches"]) == (0, 0)
    assert kelp["agree"] and not car["agree"] and not chk["agree"]
    assert car["cycles_per_frame"] == [200_001 + i for i in range(5)]
    assert car["cycles"] == dict(min=200_001, max=200_005, mean=200_003.0)
    assert car["frame_clocks"] > car["cycles"]["max"]
    assert (chk["rtl_model_position_mismatches"], chk["rtl_model_psr_mismatches"]) == (1, 1)
    # the reference is the evaluated model: the same boxes as its run on the whole sequence
    assert car["model_equals_main_run"] is True and kelp["model_equals_main_run"] is True
    assert car["size"] == [360, 240] and kelp["size"] == [640, 360]
    # the rest of the results is the saved run's; the old "not built" error is gone
    for name in TRACKERS:
        assert r["trackers"][name] == before["trackers"][name]
    assert r["sequences"] == before["sequences"]
    assert list(r["trackers"]).index("mosse4k-rtl") == list(before["trackers"]).index(
        "mosse4k-rtl")
    assert not any("not built yet" in e for e in r["errors"])
    assert any("no sequence 'nope'" in e for e in r["errors"])
    assert r["run"]["rtl_status"] == "available"
    saved = json.loads((merged / "results.json").read_text())
    assert saved["rtl_check"]["sequences"]["Car4[:6]"]["rtl_model_psr_mismatches"] == 1
    doc = (merged / "docs" / "evaluation.md").read_text()
    assert "## The RTL against the model (`mosse4k-rtl`)" in doc
    assert "does **not** equal the model" in doc and "first at frame 3 of Car4[:6]" in doc
    assert "| `mosse4k-rtl` | RTL check only (Car4[:6], kelp_occlusion[:4]): see below |" in doc
    assert "| Car4[:6] | 5 of 5 | 360x240 |" in doc
    # the RTL takes no part in the ranks and plots of the others
    assert "mosse4k-rtl" not in ev.available_trackers(r)
    assert ev.Facts(r)["rank|mosse4k-hw|all"] == ev.Facts(before)["rank|mosse4k-hw|all"]


def test_rtl_runs_only_on_check_sequences(tmp_path, fake_rtl, capsys):
    require_shared()
    common = ["--no-synthetic", "--sequences", str(CAR4), "--trackers", "mosse4k-hw",
              "mosse4k-rtl", "--jobs", "1", "--no-progress", "--psr-sweep", "--psr-hold"]
    r = ev.main(common + ["--frames", "8", "--rtl-sequences", "Car4:5",
                          "--out", str(tmp_path / "a")])
    assert list(r["trackers"]["mosse4k-hw"]["sequences"]) == ["Car4"]
    assert list(r["trackers"]["mosse4k-rtl"]["sequences"]) == ["Car4[:5]"]
    assert list(r["sequences"]) == ["Car4"] and list(r["rtl_check"]["sequences"]) == ["Car4[:5]"]
    assert r["rtl_check"]["sequences"]["Car4[:5]"]["model_equals_main_run"] is True
    assert len(fake_rtl.closed) == 1
    assert "| `mosse4k-rtl` | RTL check only (Car4[:5]): see below |" in \
        (tmp_path / "a" / "results.md").read_text()
    # --quick has no RTL check unless asked for, and says so
    r = ev.main(common + ["--quick", "--frames", "4", "--out", str(tmp_path / "b")])
    assert "mosse4k-rtl" not in r["trackers"] and "rtl_check" not in r
    assert "mosse4k-rtl: no RTL check sequences" in capsys.readouterr().err
    assert len(fake_rtl.closed) == 1


def test_rtl_check_closes_on_errors(fake_rtl):
    require_shared()
    specs, _ = ev.resolve_rtl_sequences(["Car4[:4]"], otb_paths=[CAR4])
    fake_rtl.fail_init = True
    entry, chk = ev.run_rtl_check(specs, ev.EvalOptions(), progress=False)
    assert len(fake_rtl.closed) == 1
    d = chk["sequences"]["Car4[:4]"]
    assert d["compared_frames"] == 0 and d["rtl_model_position_mismatches"] is None
    assert any("mosse4k-rtl: init failed: RuntimeError" in e for e in chk["errors"])
    assert not chk["agree"]
    fake_rtl.fail_init, fake_rtl.fail_update_at = False, 2
    entry, chk = ev.run_rtl_check(specs, ev.EvalOptions(), progress=False)
    assert len(fake_rtl.closed) == 2
    d = chk["sequences"]["Car4[:4]"]
    # the co-simulation is out of step after a failed frame: the run stops there
    assert d["compared_frames"] == 1 and d["rtl_failed_frames"] == 2
    assert any("update failed on frame 3: TimeoutError" in e for e in chk["errors"])
    assert any("stopped after the failure on frame 3" in e for e in chk["errors"])
    assert "gave no result" in ev.rtl_summary(dict(rtl_check=chk, trackers={}))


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
    # boxes without the scale search keep the initial size, OpenCV's MOSSE
    # included (re-centred); with it they carry the estimated size (SIZE)
    for t in ("mosse4k-hw-noscale", "opencv-mosse"):
        b = np.array(r["trackers"][t]["sequences"]["Car4"]["boxes"])
        assert np.allclose(b[:, 2:], b[0, 2:]), t
    for t in ("mosse4k-hw", "mosse4k-float"):
        b = np.array(r["trackers"][t]["sequences"]["Car4"]["boxes"])
        assert not np.allclose(b[:, 2:], b[0, 2:]), t
    assert r["trackers"]["opencv-mosse"]["sequences"]["Car4"]["precision_20"] >= 0.9


def test_big_target_group(tmp_path):
    """--synthetic-big runs suite scenes again with big targets, in a group
    of their own (named NAME-big, the target size recorded)."""
    out = tmp_path / "big"
    ev.main(["--no-synthetic", "--synthetic-big", "easy_haze", "--width", "1280",
             "--height", "960", "--frames", "4", "--trackers", "mosse4k-hw",
             "--coast-sweep", "--margin-sweep", "--psr-sweep", "--out", str(out),
             "--no-progress"])
    r = json.loads((out / "results.json").read_text())
    meta = r["sequences"]["easy_haze-big"]
    assert meta["group"] == "synthetic-big" and meta["evaluated"]
    assert meta["source"]["big"] is True
    assert meta["source"]["scene"]["target_size"] == ev.BIG_TARGET_SIZE
    assert "synthetic-big" in r["trackers"]["mosse4k-hw"]["groups"]


def test_big_target_too_big_for_the_frame_is_one_line(capsys):
    with pytest.raises(SystemExit) as e:
        ev.main(["--no-synthetic", "--synthetic-big", "easy_haze", "--width", "640",
                 "--height", "360", "--trackers", "mosse4k-hw", "--no-progress"])
    assert e.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert "--synthetic-big easy_haze" in err and "too big" in err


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
