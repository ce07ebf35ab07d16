# SPDX-License-Identifier: BSD-2-Clause
"""Scoring one tracker's run on one sequence and averaging over sequences."""

import numpy as np

from ..metrics import evaluate

__all__ = ["mean_of", "score_run"]


def mean_of(entries):
    """Means over sequence entries: P@20, AUC and curves per sequence, FPS
    as total frames over total time."""
    entries = list(entries)
    if not entries:
        return dict(precision_20=None, auc=None, fps=None, sequences=0)
    pc = np.mean([e["precision_curve"] for e in entries], axis=0)
    sc = np.mean([e["success_curve"] for e in entries], axis=0)
    frames = sum(e["frames"] for e in entries)
    secs = sum(e["seconds"] for e in entries)
    return dict(precision_20=float(pc[20]), auc=float(sc.mean()),
                fps=(frames / secs if secs > 0 else None), sequences=len(entries),
                failures=int(sum(e["failures"] for e in entries)),
                precision_curve=[float(v) for v in pc], success_curve=[float(v) for v in sc])


def score_run(run, gt):
    """One tracker's run on one sequence against the ground truth ``gt``:
    the metrics of :func:`sim.metrics.evaluate` plus the run's own figures."""
    ev = evaluate(run["boxes"], gt, run["seconds"] if run["seconds"] > 0 else None)
    d = dict(precision_20=ev["precision_20"], auc=ev["auc"], fps=ev["fps"],
             failures=run["failures"], boxes=run["boxes"],
             center_error_px=ev["center_error_px"],
             mean_center_error_px=ev["mean_center_error"],
             precision_curve=ev["precision_curve"], success_curve=ev["success_curve"],
             resolution=run["resolution"], scale=run["scale"], frames=len(gt),
             seconds=run["seconds"], errors=run["errors"])
    for key in ("gated_frames", "mean_psr", "psr"):
        if key in run:
            d[key] = run[key]
    return d
