# SPDX-License-Identifier: BSD-2-Clause
"""The RTL check: ``mosse4k-rtl`` (the emitted Verilog under Verilator)
against ``mosse4k-hw`` (the bit-exact model) frame by frame on the same
frames, and its place in results.json."""

import numpy as np

from rtl.spec import timing

from .protocol import HW_FPS, HW_FPS_KEY, RTL_NAME, RTL_REFERENCE
from .registry import TRACKERS, EvalOptions
from .scoring import mean_of, score_run

__all__ = ["rtl_results", "put_rtl", "frame_clocks"]


def _seq_base(name):
    """``Car4[:40]`` -> ``Car4``."""
    return name.split("[:")[0]


def frame_clocks(size):
    """Clocks per frame of the raster the test bench streams at ``size``
    (``rtl.spec.timing.frame_clocks``)."""
    return timing.frame_clocks(int(size[0]), int(size[1]))


def _box_diff(a, b):
    return max(abs(float(x) - float(y)) for x, y in zip(a, b))


def _count_mismatches(r_boxes, m_boxes, r_steps, m_steps):
    """Frame-by-frame comparison of the RTL's and the model's tracked frames
    (``*_steps[k - 1]`` is the update of 0-based frame k, None where it
    raised).

    Returns
    -------
    tuple
        Position, PSR and update mismatches, frames the RTL failed, the first
        mismatching frame (1-based) or None, and the position difference (px)
        of every compared frame.
    """
    pos = psr = upd = failed = 0
    first = None
    diffs = []
    for k in range(1, len(r_boxes)):
        r, m = r_steps[k - 1], m_steps[k - 1]
        if r is None or m is None:
            failed += r is None
            continue
        diff = _box_diff(r_boxes[k], m_boxes[k])
        diffs.append(diff)
        # A box is a float; 1e-6 px tells a real move from float noise.
        bad = [diff > 1e-6, r["psr"] != m["psr"], r["updated"] != m["updated"]]
        pos, psr, upd = pos + bad[0], psr + bad[1], upd + bad[2]
        if any(bad) and first is None:
            first = k + 1
    return pos, psr, upd, failed, first, diffs


def _compare_rtl(o, main_trackers=None):
    """One RTL check sequence: ``mosse4k-rtl`` against ``mosse4k-hw`` frame
    by frame. Returns ``(check_entry, rtl_score or None)``."""
    d = dict(source=o["source"], frames=o.get("frames"), size=o.get("size"),
             attributes=o.get("attributes", []), errors=list(o["errors"]),
             wall_s=o.get("wall_s"), evaluated="trackers" in o, compared_frames=0,
             rtl_failed_frames=None, rtl_model_position_mismatches=None,
             rtl_model_psr_mismatches=None, rtl_model_update_mismatches=None,
             first_mismatch_frame=None, max_position_diff_px=None, cycles_per_frame=[],
             cycles=None, frame_clocks=(frame_clocks(o["size"]) if o.get("size") else None),
             model_equals_main_run=None, agree=False)
    if "trackers" not in o:
        return d, None
    gt = o["ground_truth"]
    n = len(gt)
    rt, mt = o["trackers"][RTL_NAME], o["trackers"][RTL_REFERENCE]
    for t in (rt, mt):
        d["errors"] += t["errors"]
    s_rtl, s_ref = score_run(rt, gt), score_run(mt, gt)
    s_rtl["init_seconds"] = rt.get("init_seconds")
    s_rtl["sim_fps"] = ((n - 1) / (rt["seconds"] - rt.get("init_seconds", 0.0))
                        if rt["seconds"] - rt.get("init_seconds", 0.0) > 0 and n > 1 else None)
    r_steps = rt.get("steps") or []
    m_steps = mt.get("steps") or []
    r_steps = r_steps + [None] * (n - 1 - len(r_steps))
    m_steps = m_steps + [None] * (n - 1 - len(m_steps))
    pos, psr, upd, failed, first, diffs = _count_mismatches(rt["boxes"], mt["boxes"],
                                                            r_steps, m_steps)
    d["compared_frames"] = len(diffs)
    cycles = [st["cycles"] for st in r_steps if st and st.get("cycles") is not None]
    d.update(rtl_failed_frames=failed, cycles_per_frame=cycles,
             cycles=(dict(min=min(cycles), max=max(cycles), mean=float(np.mean(cycles)))
                     if cycles else None),
             rtl_psr_q16=[st["psr"] if st else None for st in r_steps],
             model_psr_q16=[st["psr"] if st else None for st in m_steps],
             rtl_updated=[st["updated"] if st else None for st in r_steps],
             model_updated=[st["updated"] if st else None for st in m_steps],
             rtl=dict((k, s_rtl[k]) for k in ("precision_20", "auc", "failures", "fps",
                                               "seconds", "init_seconds", "sim_fps",
                                               "resolution")),
             model=dict((k, s_ref[k]) for k in ("precision_20", "auc", "failures", "fps",
                                                 "seconds", "resolution")),
             rtl_gated_frames=rt.get("gated_frames"), model_gated_frames=mt.get("gated_frames"),
             rtl_boxes=rt["boxes"], model_boxes=mt["boxes"])
    if d["compared_frames"]:
        d.update(rtl_model_position_mismatches=pos, rtl_model_psr_mismatches=psr,
                 rtl_model_update_mismatches=upd, first_mismatch_frame=first,
                 max_position_diff_px=max(diffs))
    d["agree"] = bool(d["compared_frames"] == n - 1 and n > 1 and pos == psr == upd == 0)
    # The reference is the evaluated tracker: its boxes equal the first N of
    # its run on the whole sequence (when that sequence was evaluated too).
    main = ((main_trackers or {}).get(RTL_REFERENCE) or {}).get("sequences", {}).get(
        _seq_base(o["name"]))
    if main and "boxes" in main and len(main["boxes"]) >= n:
        d["model_equals_main_run"] = all(_box_diff(a, b) <= 1e-9
                                         for a, b in zip(main["boxes"][:n], mt["boxes"]))
    s_rtl["check"] = o["name"]
    return d, s_rtl


def rtl_results(rtl_outputs, unavailable=None, requested=(), opts=None, main_trackers=None):
    """The ``mosse4k-rtl`` tracker entry and the ``rtl_check`` section of
    results.json from the outputs of the RTL check sequences.

    ``unavailable``: why the RTL could not run (then nothing was run).
    """
    opts = opts or EvalOptions()
    spec = TRACKERS[RTL_NAME]
    check = dict(status=unavailable or "available", reference=RTL_REFERENCE,
                 psr_threshold=opts.psr_threshold, requested=list(requested), sequences={},
                 errors=[])
    if unavailable:
        entry = dict(available=False, error=unavailable,
                     mean=dict(precision_20=None, auc=None, fps=None), sequences={})
        check["errors"].append(unavailable)
    else:
        seqs = {}
        for o in rtl_outputs:
            d, sc = _compare_rtl(o, main_trackers)
            check["sequences"][o["name"]] = d
            check["errors"] += [e if e.startswith("sequence ") else f"sequence {o['name']}: {e}"
                                for e in d["errors"]]
            if sc is not None:
                seqs[o["name"]] = sc
        done = [d for d in check["sequences"].values() if d["compared_frames"]]
        # The simulation's speed: tracked frames over update time, of the runs
        # that got through (a failed start-up has no update time to speak of).
        ran = [sc for k, sc in seqs.items() if check["sequences"][k]["compared_frames"]]
        tracked = sum(sc["frames"] - 1 for sc in ran)
        upd_s = sum(sc["seconds"] - (sc.get("init_seconds") or 0.0) for sc in ran)
        res = sorted({sc["resolution"] for sc in seqs.values() if sc.get("resolution")})
        entry = dict(available=True, check_only=True, mean=mean_of(seqs.values()), groups={},
                     attributes={}, resolution=({"rtl check": ", ".join(res)} if res else {}),
                     sequences=seqs,
                     gated_frames=sum(sc.get("gated_frames", 0) for sc in seqs.values()),
                     sim_fps=(tracked / upd_s if upd_s > 0 else None),
                     init_s=[sc.get("init_seconds") for sc in seqs.values()])
        for key in ("rtl_model_position_mismatches", "rtl_model_psr_mismatches",
                    "rtl_model_update_mismatches", "compared_frames", "rtl_failed_frames"):
            entry[key] = sum(d[key] for d in done) if done else None
        check["agree"] = bool(check["sequences"]) and all(
            d["agree"] for d in check["sequences"].values())
        for key in ("rtl_model_position_mismatches", "rtl_model_psr_mismatches",
                    "rtl_model_update_mismatches", "compared_frames"):
            check[key] = entry[key]
    entry.update(family=spec.family, description=spec.description,
                 psr_threshold=opts.psr_threshold, **{HW_FPS_KEY: HW_FPS})
    return entry, check


def put_rtl(results, entry, check):
    """Put the RTL entry (in registry order) and the check into ``results``,
    replacing an earlier check's entry and errors."""
    old = results.get("rtl_check") or {}
    old_errs = set(old.get("errors", []))
    old_entry = results["trackers"].get(RTL_NAME) or {}
    if old_entry.get("error"):
        old_errs.add(old_entry["error"])
    results["errors"] = [e for e in results.get("errors", []) if e not in old_errs]
    results["errors"] += check["errors"]
    trackers = dict(results["trackers"])
    trackers[RTL_NAME] = entry
    order = list(TRACKERS)
    results["trackers"] = dict(sorted(trackers.items(), key=lambda kv: (
        order.index(kv[0]) if kv[0] in order else len(order))))
    results["rtl_check"] = check
    results.setdefault("run", {})["rtl_status"] = check["status"]

