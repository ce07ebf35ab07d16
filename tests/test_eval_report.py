# SPDX-License-Identifier: BSD-2-Clause
"""docs/evaluation.md from small fake results (no video, no tracking): the
template renders, its words follow the numbers, a missing figure is a
KeyError naming it; and the exit status of ``python -m sim.eval``."""

import copy
import re
import subprocess
import sys

import numpy as np
import pytest

from sim import eval as ev
from sim.eval.report import parse_template, render_template

N = 12                  # frames per fake sequence
GT_BOX = (100.0, 80.0, 40.0, 24.0)
# Per tracker: how far (px a frame) its box drifts from the ground truth.
DRIFT = {"mosse4k-hw": 0.2, "mosse4k-hw-nogate": 0.25, "mosse4k-float": 0.2,
         "opencv-mosse": 6.0, "nanotrack": 1.0, "mosse4k-hw@psr=6+hold": 0.1}
OURS = {"mosse4k-hw", "mosse4k-hw-nogate", "mosse4k-float", "mosse4k-hw@psr=6+hold"}
SEQUENCES = {"kelp_occlusion": ("synthetic", ["occlusion", "turbidity"]),
             "snowstorm": ("synthetic", ["marine_snow"]),
             "Car4": ("real", [])}


def fake_output(name, group, attributes, rng):
    """What :func:`sim.eval.evaluate_sequence` returns for one sequence."""
    gt = [[GT_BOX[0] + 2 * k, GT_BOX[1] + k, GT_BOX[2], GT_BOX[3]] for k in range(N)]
    out = dict(name=name, group=group, errors=[], frames=N, size=[640, 360],
               attributes=attributes, ground_truth=gt, wall_s=1.0, trackers={},
               source=(dict(kind="synthetic", scene={}) if group == "synthetic" else
                       dict(kind="otb", path=f"/nonexistent/otb/{name}", max_frames=None)))
    if group == "synthetic":
        # the target hidden over the middle third
        out["occlusion"] = [1.0 if N // 3 <= k < 2 * N // 3 else 0.0 for k in range(N)]
    for t, drift in DRIFT.items():
        boxes = [[b[0] + drift * k + rng.normal(0, 0.1), b[1], b[2], b[3]]
                 for k, b in enumerate(gt)]
        run = dict(boxes=boxes, failures=int(drift > 5) * (N - 1), seconds=0.5 + drift,
                   init_seconds=0.01, resolution="640x360", scale=1.0, errors=[])
        if t in OURS:
            psr = [float(v) for v in rng.uniform(15, 30, N - 1)]
            for k in range(1, N):
                if out.get("occlusion") and out["occlusion"][k]:
                    psr[k - 1] = float(rng.uniform(2, 5))
            run.update(psr=psr, gated_frames=sum(p < 4 for p in psr),
                       mean_psr=float(np.mean(psr)))
        out["trackers"][t] = run
    return out


def fake_results():
    rng = np.random.default_rng(1234)
    outputs = [fake_output(n, g, a, rng) for n, (g, a) in SEQUENCES.items()]
    trackers = [t for t in DRIFT if "@" not in t]
    results = ev.aggregate(outputs, trackers, {}, sweep=[(6.0, True)], opts=ev.EvalOptions())
    results["run"] = dict(date="2026-01-01T00:00:00+00:00", wall_s=60.0, jobs=2,
                          cpu_count=2, opencv="x", numpy="y", psr_threshold=4.0,
                          rtl_status="not probed")
    return results


@pytest.fixture
def results():
    return fake_results()


def test_report_renders_from_fake_results(results):
    doc = ev.render_docs(results, ["overall.png"])
    assert "${" not in doc and "n/a" not in doc
    hw = results["trackers"]["mosse4k-hw"]
    # figures are the results' own
    assert f"AUC {hw['groups']['synthetic']['auc']:.3f}" in doc
    assert f"Occlusion AUC {hw['attributes']['occlusion']['auc']:.3f}" in doc
    fails = results["trackers"]["opencv-mosse"]["sequences"]["snowstorm"]["failures"]
    assert f"On snowstorm it reports failure on {fails} of {N - 1} tracked frames." in doc
    # words chosen from the numbers: ours drifts least, OpenCV's MOSSE most
    assert "Against OpenCV's MOSSE (AUC" in doc and ") it is above:" in doc
    aucs = sorted((t["mean"]["auc"] for t in results["trackers"].values()), reverse=True)
    rank = aucs.index(hw["mean"]["auc"]) + 1
    assert f"Over all sequences it is {rank}{['st', 'nd', 'rd'][rank - 1]} of 5" in doc
    # only OpenCV's MOSSE drifts more than 20 px (6 px a frame over 12 frames)
    assert "On kelp_occlusion `opencv-mosse` got more than 20 px off" in doc
    assert "the two ranges do not overlap" in doc
    # sections about what the run lacks are left out, not filled with "n/a"
    assert "**Marine snow.**" not in doc and "**Jogging-1.**" not in doc
    assert "![precision and success, all sequences](img/eval_overall.png)" in doc


def test_report_words_follow_the_numbers(results):
    worse = copy.deepcopy(results)
    # the float reference far better: the model is now "below" it
    worse["trackers"]["mosse4k-float"]["mean"]["auc"] = 0.999
    doc = ev.render_docs(worse, [])
    assert "The bit-exact model is below the float64 reference" in doc
    assert "The bit-exact model is below" not in ev.render_docs(results, [])


def test_missing_figure_is_a_key_error_naming_it(results):
    del results["trackers"]["mosse4k-hw"]["sequences"]["kelp_occlusion"]["center_error_px"]
    with pytest.raises(KeyError, match=re.escape("lost|kelp_occlusion")) as e:
        ev.render_docs(results, [])
    assert "center_error_px" in str(e.value)


def test_missing_tracker_field_is_a_key_error(results):
    del results["trackers"]["opencv-mosse"]["sequences"]["snowstorm"]["failures"]
    with pytest.raises(KeyError, match=re.escape("fail|opencv-mosse|snowstorm")):
        ev.render_docs(results, [])


def test_unknown_key_and_block_are_key_errors(results):
    with pytest.raises(KeyError, match=re.escape("'nope|x'")):
        render_template(results, {}, "%% section a:\n${nope|x}")
    with pytest.raises(KeyError, match="'summary_table': no such block"):
        render_template(results, {}, "%% section a:\n${summary_table}")
    with pytest.raises(ValueError, match="unknown section condition"):
        render_template(results, {}, "%% section a: bogus:1\ntext")


def test_template_sections_parse():
    names = [n for n, _, _ in parse_template(ev.report.TEMPLATE.read_text())]
    assert names[0] == "head" and names[-1] == "errors"
    assert len(names) == len(set(names))


# -- exit status ---------------------------------------------------------------

def test_exit_status(results):
    assert ev.exit_status(results) == (0, None)
    results["errors"] = ["sequence x: broken"]
    results["sequences"]["x"] = dict(evaluated=False)
    status, msg = ev.exit_status(results)
    assert status == 1 and msg.startswith("1 of 4 sequence(s) failed")
    for m in results["sequences"].values():
        m["evaluated"] = False
    status, msg = ev.exit_status(results)
    assert status == 1 and msg.startswith("every sequence failed")


def test_every_sequence_failed_exits_non_zero(tmp_path, capsys):
    status = ev.run(["--no-synthetic", "--sequences", str(tmp_path / "missing"),
                     "--trackers", "mosse4k-hw", "--psr-sweep", "--psr-hold",
                     "--rtl-sequences", "--jobs", "1", "--no-progress",
                     "--out", str(tmp_path / "out")])
    assert status == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1] == "python -m sim.eval: every sequence failed (1 of 1); nothing was scored"


def test_unwritable_out_is_one_line():
    p = subprocess.run([sys.executable, "-m", "sim.eval", "--out", "/dev/null/x"],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 2
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in p.stderr, p.stderr
    assert lines[0].startswith("python -m sim.eval: error: --out /dev/null/x:")
