# SPDX-License-Identifier: BSD-2-Clause
"""Ground-truth problems in an OTB folder are reported with the sequence, the
line and how the frame is scored; a frame of another size stops the sequence."""

import dataclasses

import cv2
import numpy as np
import pytest

from sim.metrics import iou
from sim.otb import OtbSequence, SequenceError
from sim.scenes import Scene, SceneConfig, write_otb

CFG = SceneConfig("gt", width=320, height=240, frames=6, seed=11, attributes=("turbidity",),
                  strength=0.5, target_size=30)


@pytest.fixture
def folder(tmp_path):
    return write_otb(Scene(dataclasses.replace(CFG)), tmp_path)


def _set_line(folder, n, text):
    gt = folder / "groundtruth_rect.txt"
    lines = gt.read_text().splitlines()
    lines[n - 1] = text
    gt.write_text("\n".join(lines) + "\n")


def test_clean_folder_has_no_warnings(folder):
    assert OtbSequence(folder).warnings == []


@pytest.mark.parametrize("box", ["10,10,-20,30", "10,10,20,0"])
def test_first_line_non_positive_size(folder, box):
    _set_line(folder, 1, box)
    with pytest.raises(SequenceError) as e:
        OtbSequence(folder)
    msg = str(e.value)
    assert "line 1: non-positive size" in msg and box in msg
    assert "np.float64" not in msg and "outside" not in msg


def test_first_line_outside(folder):
    _set_line(folder, 1, "1000,10,20,30")
    with pytest.raises(SequenceError, match=r"line 1: centre outside the frame: box "
                                            r"1000,10,20,30 has its centre at \(1010, 25\), "
                                            r"outside the 320x240 frame"):
        OtbSequence(folder)


def test_later_lines_reported(folder):
    _set_line(folder, 3, "50,60,0,20")
    _set_line(folder, 4, "-40,60,-10,-20")
    _set_line(folder, 5, "400,60,20,20")
    w = OtbSequence(folder).warnings
    assert len(w) == 3, w
    assert w[0].startswith(f"sequence {folder.name}: groundtruth_rect.txt line 3: "
                           "non-positive size: box 50,60,0,20")
    assert "line 4: non-positive size" in w[1]
    assert "line 5: centre outside the frame" in w[2]
    assert all("scored as given" in s for s in w)


def test_non_positive_box_scores_iou_zero():
    """What the warning says: a box with w or h <= 0 has IoU 0 with any box."""
    pred = np.array([[50, 60, 20, 20]] * 3, dtype=float)
    gt = np.array([[50, 60, 0, 20], [40, 50, -10, -20], [55, 65, 20, -5]], dtype=float)
    np.testing.assert_array_equal(iou(pred, gt), 0.0)


def test_frame_of_another_size(folder):
    img = folder / "img" / "0004.jpg"
    cv2.imwrite(str(img), np.zeros((120, 160, 3), np.uint8))
    seq = OtbSequence(folder)
    seq.frame(2)
    with pytest.raises(SequenceError, match=r"frame 4 \(0004.jpg\) is 160x120, frame 1 is 320x240"):
        seq.frame(3)
