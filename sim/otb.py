# SPDX-License-Identifier: BSD-2-Clause
"""Loader for sequences in OTB layout: ``img/*.jpg`` (or .png) in name order
and ``groundtruth_rect.txt`` with one ``x,y,w,h`` line a frame (comma, tab or
space separated)."""

import pathlib
import re

import cv2
import numpy as np

__all__ = ["SequenceError", "OtbSequence", "load_groundtruth", "find_sequences"]

_SPLIT = re.compile(r"[,\t ]+")


class SequenceError(ValueError):
    """A sequence folder that cannot be used; the message names it and the line."""


def load_groundtruth(path, name=None):
    path = pathlib.Path(path)
    name = name or path.parent.name
    if not path.is_file():
        raise SequenceError(f"sequence {name}: {path} is missing")
    boxes = []
    for lineno, line in enumerate(path.read_text().splitlines(), start=1):
        s = line.strip()
        if not s:
            continue
        parts = [p for p in _SPLIT.split(s) if p]
        if len(parts) != 4:
            raise SequenceError(f"sequence {name}: {path.name} line {lineno}: expected 4 values "
                                f"x,y,w,h, got {line!r}")
        try:
            vals = [float(p) for p in parts]
        except ValueError:
            raise SequenceError(f"sequence {name}: {path.name} line {lineno}: not numbers: "
                                f"{line!r}") from None
        if not all(np.isfinite(vals)):
            raise SequenceError(f"sequence {name}: {path.name} line {lineno}: non-finite value")
        boxes.append(vals)
    if not boxes:
        raise SequenceError(f"sequence {name}: {path.name} is empty")
    return np.array(boxes, dtype=np.float64)


def _fmt_box(box):
    return ",".join(f"{float(v):g}" for v in box)


#: How a frame with each kind of ground-truth problem is scored (sim/metrics.py).
_SCORED = {
    "non-positive size": "its IoU is 0; its centre error is measured from x + w/2, y + h/2",
    "centre outside the frame": "IoU and centre error against the box as written",
}


def _box_problem(box, w, h):
    """Why ``box`` (x, y, w, h) is not a box with its centre in a ``w`` x ``h``
    frame, as ``"kind: detail"``, or None."""
    x, y, bw, bh = (float(v) for v in box)
    if bw <= 0 or bh <= 0:
        return f"non-positive size: box {_fmt_box(box)} (w and h must be > 0)"
    cx, cy = x + bw / 2, y + bh / 2
    if not (0 <= cx < w and 0 <= cy < h):
        return (f"centre outside the frame: box {_fmt_box(box)} has its centre at "
                f"({cx:g}, {cy:g}), outside the {w}x{h} frame")
    return None


class OtbSequence:
    """A sequence folder.

    Parameters
    ----------
    root : path
        The folder holding ``img/`` and ``groundtruth_rect.txt``.
    max_frames : int or None
        Use only the first frames.

    Raises
    ------
    SequenceError
        Missing folder or files, a ground-truth line that does not parse,
        fewer ground-truth lines than frames, a first box with a
        non-positive size or its centre outside the first frame; from
        :meth:`frame`, an unreadable frame or one of another size than the
        first.

    Attributes
    ----------
    warnings : list of str
        One line for each later ground-truth box with a non-positive size
        or its centre outside the frame: the sequence, the line and how the
        frame is scored.
    """

    def __init__(self, root, max_frames=None):
        self.root = pathlib.Path(root)
        self.name = self.root.name
        if not self.root.is_dir():
            raise SequenceError(f"sequence {self.name}: folder {self.root} does not exist")
        img = self.root / "img"
        if not img.is_dir():
            raise SequenceError(f"sequence {self.name}: {img} is missing")
        files = sorted(p for p in img.iterdir() if p.suffix.lower() in (".jpg", ".jpeg", ".png"))
        if not files:
            raise SequenceError(f"sequence {self.name}: no frames in {img}")
        gt = load_groundtruth(self.root / "groundtruth_rect.txt", self.name)
        if len(gt) < len(files):
            raise SequenceError(f"sequence {self.name}: groundtruth_rect.txt has {len(gt)} lines "
                                f"for {len(files)} frames (short from line {len(gt) + 1})")
        if max_frames is not None:
            files = files[:max_frames]
        self.files = files
        self.gt = gt[:len(files)]
        att = self.root / "attributes.txt"
        self.attributes = tuple(a.strip() for a in att.read_text().split() if a.strip()) \
            if att.is_file() else ()
        self.size = None
        first = self.frame(0)
        h, w = first.shape[:2]
        self.size = (w, h)
        problem = _box_problem(self.gt[0], w, h)
        if problem:
            raise SequenceError(f"sequence {self.name}: groundtruth_rect.txt line 1: {problem}")
        #: One line for each later ground-truth box that is not a box inside the frame,
        #: naming the sequence and the line and saying how the frame is scored.
        self.warnings = [
            f"sequence {self.name}: groundtruth_rect.txt line {k + 1}: {problem}; "
            f"scored as given ({_SCORED[problem.split(':')[0]]})"
            for k in range(1, len(self.gt))
            if (problem := _box_problem(self.gt[k], w, h))]

    def __len__(self):
        return len(self.files)

    def frame(self, k):
        """RGB uint8 frame ``k``."""
        path = self.files[k]
        bgr = cv2.imread(str(path), cv2.IMREAD_COLOR)
        if bgr is None:
            raise SequenceError(f"sequence {self.name}: frame {path.name} is unreadable")
        if self.size is not None and (bgr.shape[1], bgr.shape[0]) != self.size:
            raise SequenceError(f"sequence {self.name}: frame {k + 1} ({path.name}) is "
                                f"{bgr.shape[1]}x{bgr.shape[0]}, frame 1 is "
                                f"{self.size[0]}x{self.size[1]}")
        return cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)

    def box(self, k):
        return tuple(float(v) for v in self.gt[k])

    def boxes(self):
        return self.gt.copy()

    def __iter__(self):
        for k in range(len(self)):
            yield self.frame(k), self.box(k)


def find_sequences(dirs):
    """Sequence folders under each of ``dirs`` (a folder that is itself a
    sequence counts as one)."""
    out = []
    for d in dirs:
        d = pathlib.Path(d)
        if (d / "img").is_dir() or (d / "groundtruth_rect.txt").exists():
            out.append(d)
        elif d.is_dir():
            out.extend(sorted(p for p in d.iterdir() if p.is_dir()))
        else:
            out.append(d)  # reported as missing by OtbSequence
    return out
