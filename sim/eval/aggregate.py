# SPDX-License-Identifier: BSD-2-Clause
"""results.json from the per-sequence outputs of the runner, and the two
queries every renderer asks of it (which trackers ran, which sequences were
scored)."""

from .protocol import (GROUPS, HW_CLOCK_HZ, HW_CYCLES_PER_FRAME, HW_FPS, HW_FPS_KEY,
                       PLOT_ATTRIBUTES, RTL_NAME, SWEEP_PREFIX)
from .registry import TRACKERS, EvalOptions, spec_of, sweep_name
from .rtlcheck import put_rtl, rtl_results
from .scoring import mean_of, score_run

__all__ = ["aggregate", "available_trackers", "evaluated_sequences"]


def available_trackers(results):
    """Trackers run on the evaluation's sequences (not ``mosse4k-rtl``, which
    is scored on the RTL check sequences only)."""
    return [n for n, t in results["trackers"].items()
            if t.get("available") and not t.get("check_only")]


def evaluated_sequences(results, group=None, attribute=None):
    """Names of the scored sequences, optionally of one group or attribute."""
    return [n for n, m in results["sequences"].items() if m["evaluated"]
            and (group is None or m["group"] == group)
            and (attribute is None or attribute in m["attributes"])]


def _resolution_summary(seqs, meta):
    """``{group: "WxH, ..."}`` of what a tracker saw, with the scale."""
    out = {}
    for g in GROUPS:
        res = sorted({(s["resolution"], s["scale"]) for name, s in seqs.items()
                      if meta[name]["group"] == g and s["resolution"]})
        if res:
            out[g] = ", ".join(r if sc == 1 else f"{r} (1/{1 / sc:g})" for r, sc in res)
    return out


def _sequence_meta(outputs, errors):
    """``results["sequences"]``; appends each sequence's errors to ``errors``."""
    meta = {}
    for o in outputs:
        evaluated = "trackers" in o
        meta[o["name"]] = dict(group=o["group"], source=o["source"], frames=o.get("frames"),
                               size=o.get("size"), attributes=o.get("attributes", []),
                               errors=o["errors"], warnings=o.get("warnings", []),
                               evaluated=evaluated,
                               wall_s=o.get("wall_s"))
        if evaluated:
            meta[o["name"]]["ground_truth"] = o["ground_truth"]
        if "occlusion" in o:
            meta[o["name"]]["occlusion"] = o["occlusion"]
        errors.extend(o["errors"])
    return meta


def _entry(name, done, meta, errors, keep_boxes=True):
    """One tracker's scores over the scored outputs ``done``: per sequence,
    the mean, per group and per attribute. The sweep rows drop the per-frame
    lists (``keep_boxes=False``) to keep results.json small."""
    seqs = {}
    for o in done:
        s = score_run(o["trackers"][name], o["ground_truth"])
        for err in s["errors"]:
            errors.append(f"sequence {o['name']}: {err}")
        if not keep_boxes:
            for key in ("boxes", "center_error_px", "psr"):
                s.pop(key, None)
        seqs[o["name"]] = s
    e = dict(mean=mean_of(seqs.values()),
             groups={g: mean_of(v for k, v in seqs.items() if meta[k]["group"] == g)
                     for g in GROUPS if any(meta[k]["group"] == g for k in seqs)},
             attributes={a: mean_of(v for k, v in seqs.items()
                                    if a in meta[k]["attributes"])
                         for a in PLOT_ATTRIBUTES
                         if any(a in meta[k]["attributes"] for k in seqs)},
             resolution=_resolution_summary(seqs, meta), sequences=seqs)
    e["gated_frames"] = sum(s.get("gated_frames", 0) for s in seqs.values())
    return e


def _tracker_entries(tracker_names, unavailable, done, meta, errors, opts):
    """``results["trackers"]`` of the registered trackers (not the RTL's)."""
    trackers = {}
    for name in tracker_names:
        spec = spec_of(name)
        if name == RTL_NAME:
            continue        # scored on the RTL check sequences only
        if name in unavailable:
            e = dict(available=False, error=unavailable[name],
                     mean=dict(precision_20=None, auc=None, fps=None), sequences={})
            errors.append(unavailable[name])
        else:
            e = dict(available=True, **_entry(name, done, meta, errors))
        e.update(family=spec.family, description=spec.description)
        if spec.hardware:
            e[HW_FPS_KEY] = HW_FPS
        if name in ("mosse4k-hw", "mosse4k-float", "mosse4k-rtl"):
            e["psr_threshold"] = opts.psr_threshold
            e["coast_threshold"] = opts.coast_threshold
            e["scale_step"] = opts.scale_step
            e["scale_margin"] = opts.scale_margin
        elif name == "mosse4k-hw-nogate":
            e["psr_threshold"] = 0.0
        trackers[name] = e
    return trackers


def _psr_sweep(sweep, trackers, done, meta, errors, opts):
    """``results["psr_sweep"]``: the sweep runs plus the registered gate-off
    and gated trackers (which are its 0 and chosen rows)."""
    sources = {sweep_name(t, h): (t, h) for t, h in sweep}
    for name, t in (("mosse4k-hw-nogate", 0.0), ("mosse4k-hw", opts.psr_threshold)):
        if name in trackers and trackers[name].get("available"):
            sources.setdefault(name, (t, False))
    rows = {}
    for name, (t, hold) in sorted(sources.items(), key=lambda x: (x[1][1], x[1][0])):
        e = trackers[name] if name in trackers else _entry(name, done, meta, errors,
                                                          keep_boxes=False)
        frames = sum(s["frames"] - 1 for s in e["sequences"].values())
        rows[sweep_name(t, hold)[len(SWEEP_PREFIX):]] = dict(
            threshold=t, hold=hold, run=name, mean=e["mean"], groups=e["groups"],
            attributes=e["attributes"],
            gated_share=(e["gated_frames"] / frames if frames else None),
            sequences={k: dict(precision_20=v["precision_20"], auc=v["auc"],
                               gated_frames=v.get("gated_frames"))
                       for k, v in e["sequences"].items()})
    return dict(chosen=opts.psr_threshold, by_threshold=rows)


def aggregate(outputs, tracker_names, unavailable, sweep=(), opts=None, extra=None,
              rtl_outputs=(), rtl_requested=()):
    """results.json from the per-sequence outputs of
    :func:`~sim.eval.runner.evaluate_sequence`.

    Parameters
    ----------
    outputs : list of dict
        One per evaluated sequence.
    tracker_names : list of str
        The requested trackers.
    unavailable : dict
        ``{name: reason}`` of the trackers that could not run here.
    sweep : sequence of (float, bool)
        The ``mosse4k-hw@psr=T[+hold]`` runs among the outputs.
    opts : EvalOptions
    extra : dict or None
        Merged into the results (the ``run`` section).
    rtl_outputs, rtl_requested
        The outputs and names of the RTL check sequences.

    Returns
    -------
    dict
    """
    opts = opts or EvalOptions()
    errors = []
    meta = _sequence_meta(outputs, errors)
    done = [o for o in outputs if "trackers" in o]
    trackers = _tracker_entries(tracker_names, unavailable, done, meta, errors, opts)
    psr_sweep = _psr_sweep(sweep, trackers, done, meta, errors, opts) if sweep else None
    res = dict(trackers=trackers, sequences=meta, errors=errors,
               hardware=dict(clock_hz=HW_CLOCK_HZ, cycles_per_frame=HW_CYCLES_PER_FRAME,
                             fps=HW_FPS, note="4K60 input: the PL processes one frame per "
                             "input frame"))
    if psr_sweep:
        res["psr_sweep"] = psr_sweep
    if extra:
        res.update(extra)
    if RTL_NAME in tracker_names:
        entry, check = rtl_results(rtl_outputs, unavailable.get(RTL_NAME), rtl_requested,
                                   opts, trackers)
        put_rtl(res, entry, check)
    return res
