# SPDX-License-Identifier: BSD-2-Clause
"""One-pass evaluation (OPE) metrics, as in the OTB benchmark.

* centre error: Euclidean distance between box centres, in pixels;
* precision curve: share of frames with centre error <= t for t = 0..50 px,
  and P@20;
* success curve: share of frames with IoU > t for 21 thresholds
  t = 0, 0.05, .., 1, and its area under the curve (the mean of the curve);
* FPS: frames over the tracker's own time.
"""

import numpy as np

__all__ = ["centre_error", "iou", "precision_curve", "success_curve", "evaluate",
           "PRECISION_THRESHOLDS", "SUCCESS_THRESHOLDS"]

PRECISION_THRESHOLDS = np.arange(0, 51, dtype=np.float64)
SUCCESS_THRESHOLDS = np.linspace(0.0, 1.0, 21)


def _boxes(b, name):
    a = np.asarray(b, dtype=np.float64)
    if a.ndim != 2 or a.shape[1] != 4:
        raise ValueError(f"{name} must have shape (frames, 4), got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} has non-finite values")
    return a


def _pair(pred, gt):
    p = _boxes(pred, "pred")
    g = _boxes(gt, "gt")
    if p.shape != g.shape:
        raise ValueError(f"pred has {p.shape[0]} boxes, gt has {g.shape[0]}")
    return p, g


def centre_error(pred, gt):
    p, g = _pair(pred, gt)
    pc = p[:, :2] + p[:, 2:] / 2
    gc = g[:, :2] + g[:, 2:] / 2
    return np.hypot(*(pc - gc).T)


def iou(pred, gt):
    p, g = _pair(pred, gt)
    x1 = np.maximum(p[:, 0], g[:, 0])
    y1 = np.maximum(p[:, 1], g[:, 1])
    x2 = np.minimum(p[:, 0] + p[:, 2], g[:, 0] + g[:, 2])
    y2 = np.minimum(p[:, 1] + p[:, 3], g[:, 1] + g[:, 3])
    inter = np.clip(x2 - x1, 0, None) * np.clip(y2 - y1, 0, None)
    union = p[:, 2] * p[:, 3] + g[:, 2] * g[:, 3] - inter
    return np.where(union > 0, inter / np.where(union > 0, union, 1), 0.0)


def precision_curve(err):
    err = np.asarray(err, dtype=np.float64)
    return np.array([(err <= t).mean() if err.size else 0.0 for t in PRECISION_THRESHOLDS])


def success_curve(ov):
    ov = np.asarray(ov, dtype=np.float64)
    return np.array([(ov > t).mean() if ov.size else 0.0 for t in SUCCESS_THRESHOLDS])


def evaluate(pred, gt, seconds=None):
    """All OPE figures of one sequence.

    Returns
    -------
    dict with ``center_error_px`` (list), ``mean_center_error``,
    ``precision_curve``, ``precision_20``, ``success_curve``, ``auc`` and
    ``fps`` (None without ``seconds``).
    """
    err = centre_error(pred, gt)
    ov = iou(pred, gt)
    pc = precision_curve(err)
    sc = success_curve(ov)
    n = len(err)
    return dict(
        center_error_px=[float(e) for e in err],
        mean_center_error=float(err.mean()) if n else 0.0,
        precision_curve=[float(v) for v in pc],
        precision_20=float(pc[20]),
        success_curve=[float(v) for v in sc],
        auc=float(sc.mean()),
        fps=(float(n / seconds) if seconds else None),
    )
