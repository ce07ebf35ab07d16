# SPDX-License-Identifier: BSD-2-Clause
"""The markdown tables of a run and the RTL check's computed paragraphs
(their wording is chosen from the numbers)."""

import pathlib

import numpy as np

from rtl.spec import timing

from .aggregate import available_trackers, evaluated_sequences
from .protocol import (GROUPS, HW_CLOCK_HZ, HW_CYCLES_PER_FRAME, HW_FPS, HW_FPS_KEY,
                       PLOT_ATTRIBUTES, RTL_NAME, RTL_REFERENCE)

__all__ = ["fmt", "fmt_fps", "summary_table", "sequence_table", "attribute_table", "rtl_table",
           "rtl_summary", "rtl_cycles_text", "sweep_table", "readme_reference",
           "reference_table", "sweep_changes", "error_list"]


def fmt(v, nd=3):
    """``v`` with ``nd`` decimals, or an en dash for a missing figure."""
    return "–" if v is None else f"{v:.{nd}f}"


def fmt_fps(v):
    """A frame rate: no decimals from 10 fps up, one below."""
    if v is None:
        return "–"
    return f"{v:.0f}" if v >= 10 else f"{v:.1f}"


def _sim_fps(v):
    """A simulation's frames per second (often well below 1)."""
    if v is None:
        return "–"
    return fmt_fps(v) if v >= 10 else f"{v:#.2g}"


def _sim_speeds(t, sentence=False):
    """``mosse4k-rtl``'s simulation speed per frame size (a table cell, or
    with ``sentence`` the words "X fps at WxH and Y fps at WxH")."""
    by_res = {}
    for sc in t.get("sequences", {}).values():
        if sc.get("sim_fps"):
            by_res.setdefault(sc.get("resolution"), []).append(sc)
    if not by_res:
        return "–"
    parts = []
    for res, scs in sorted(by_res.items(), key=lambda kv: [int(x) for x in
                                                           (kv[0] or "0x0").split("x")]):
        frames = sum(sc["frames"] - 1 for sc in scs)
        secs = sum(sc["seconds"] - (sc.get("init_seconds") or 0.0) for sc in scs)
        parts.append(f"{_sim_fps(frames / secs)}{' fps' if sentence else ''} at {res}")
    if sentence:
        return " and ".join(parts)
    return ", ".join(parts) + " (simulation)"


def _cell(s):
    """P@20 / AUC of a score entry (a dash without one)."""
    return f"{fmt(s['precision_20'])} / {fmt(s['auc'])}" if s else "–"


def _bold_best(cells, values):
    """``cells`` with the best of ``values`` in bold."""
    best = max((v for v in values if v is not None), default=None)
    return [f"**{c}**" if v is not None and best is not None and v >= best - 1e-9 else c
            for c, v in zip(cells, values)]


def _res_text(t):
    """The resolutions a tracker saw, per group."""
    r = t.get("resolution") or {}
    return "; ".join(f"{v} ({k})" for k, v in r.items()) or "–"


def summary_table(results):
    """One row per tracker: means, failures, speed and resolution."""
    names = list(results["trackers"])
    groups = [g for g in GROUPS if evaluated_sequences(results, g)]
    head = ["tracker", "all P@20 / AUC"] + [f"{g} P@20 / AUC" for g in groups] + \
        ["failures", "FPS (CPU)", f"FPS (HW @ {HW_CLOCK_HZ / 1e6:g} MHz)", "resolution seen"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for n in names:
        t = results["trackers"][n]
        if not t.get("available"):
            lines.append(f"| {n} | not run: {t['error']} |" + " |" * (len(head) - 2))
            continue
        if t.get("check_only"):
            seqs = ", ".join(t["sequences"]) or "none"
            row = [f"`{n}`", f"RTL check only ({seqs}): see below"] + ["–"] * len(groups) + \
                [str(t["mean"].get("failures", 0)), _sim_speeds(t),
                 fmt_fps(t.get(HW_FPS_KEY)), _res_text(t)]
            lines.append("| " + " | ".join(row) + " |")
            continue
        m = t["mean"]
        row = [f"`{n}`", _cell(m)] + [_cell(t["groups"].get(g)) for g in groups] + \
            [str(m.get("failures", 0)), fmt_fps(m["fps"]),
             fmt_fps(t.get(HW_FPS_KEY)) if t.get(HW_FPS_KEY) else "–", _res_text(t)]
        lines.append("| " + " | ".join(row) + " |")
    return "\n".join(lines)


def sequence_table(results):
    """One row per scored sequence, one column per tracker."""
    names = available_trackers(results)
    head = ["sequence", "group", "frames", "size"] + [f"`{n}`" for n in names]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for s, m in results["sequences"].items():
        if not m["evaluated"]:
            continue
        cells = [_cell(results["trackers"][n]["sequences"].get(s)) for n in names]
        aucs = [results["trackers"][n]["sequences"].get(s, {}).get("auc") for n in names]
        size = f"{m['size'][0]}x{m['size'][1]}"
        lines.append("| " + " | ".join([s, m["group"], str(m["frames"]), size]
                                       + _bold_best(cells, aucs)) + " |")
    cells = [_cell(results["trackers"][n]["mean"]) for n in names]
    aucs = [results["trackers"][n]["mean"]["auc"] for n in names]
    lines.append("| " + " | ".join(["**mean**", "", "", ""] + _bold_best(cells, aucs)) + " |")
    fps = [fmt_fps(results["trackers"][n]["mean"]["fps"]) for n in names]
    lines.append("| FPS (CPU) | | | | " + " | ".join(fps) + " |")
    return "\n".join(lines)


def attribute_table(results):
    """One row per attribute with scored sequences."""
    names = available_trackers(results)
    head = ["attribute", "sequences"] + [f"`{n}`" for n in names]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for a in PLOT_ATTRIBUTES:
        seqs = evaluated_sequences(results, attribute=a)
        if not seqs:
            continue
        ms = [results["trackers"][n]["attributes"].get(a) for n in names]
        cells = [_cell(m) for m in ms]
        lines.append("| " + " | ".join([a.replace("_", " "), str(len(seqs))]
                                       + _bold_best(cells, [m and m["auc"] for m in ms]))
                     + " |")
    return "\n".join(lines)


def _int(v):
    """An integer with thousands separators (a dash for None)."""
    return "–" if v is None else f"{v:,}"


def _cycles_text(c):
    """The CYCLES register's range, ``min-max``."""
    if not c:
        return "–"
    if c["min"] == c["max"]:
        return f"{c['min']:,}"
    return f"{c['min']:,}–{c['max']:,}"


def rtl_table(results):
    """The RTL check: per sequence the RTL and the model on the same frames."""
    chk = results.get("rtl_check")
    if not chk or not chk.get("sequences"):
        return ""
    head = ["sequence", "tracked frames", "size", f"`{RTL_NAME}` P@20 / AUC",
            f"`{RTL_REFERENCE}` P@20 / AUC", "position mismatches", "PSR mismatches",
            "update mismatches", "cycles / frame (CYCLES)", "frame period (clocks)",
            "simulation s / frame", "start-up s"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for name, d in chk["sequences"].items():
        if not d.get("evaluated"):
            why = (d.get("errors") or ["not run"])[0].splitlines()[0]
            lines.append(f"| {name} | not run: {why} |" + " |" * (len(head) - 2))
            continue
        r, m = d["rtl"], d["model"]
        size = f"{d['size'][0]}x{d['size'][1]}"
        per = (1 / r["sim_fps"]) if r.get("sim_fps") else None
        tracked = f"{d['compared_frames']} of {d['frames'] - 1}"
        lines.append("| " + " | ".join([
            name, tracked, size, _cell(r), _cell(m), _int(d["rtl_model_position_mismatches"]),
            _int(d["rtl_model_psr_mismatches"]), _int(d["rtl_model_update_mismatches"]),
            _cycles_text(d.get("cycles")), _int(d.get("frame_clocks")),
            fmt(per, 1), fmt(r.get("init_seconds"), 0)]) + " |")
    return "\n".join(lines)


def rtl_summary(results):
    """One honest paragraph on the RTL check's outcome ("" without a check)."""
    chk = results.get("rtl_check")
    if not chk:
        return ""
    if chk.get("status") != "available":
        return (f"`{RTL_NAME}` did not run: {chk['status']}. The rest of the page is the "
                f"bit-exact model's.")
    done = {k: d for k, d in chk["sequences"].items() if d.get("compared_frames")}
    if not done:
        return (f"`{RTL_NAME}` was available but no RTL check sequence was compared "
                f"(see the errors).")
    n = sum(d["compared_frames"] for d in done.values())
    names = ", ".join(done)
    bad = {k: d for k, d in done.items() if d["rtl_model_position_mismatches"]
           or d["rtl_model_psr_mismatches"] or d["rtl_model_update_mismatches"]}
    failed = sum(d["rtl_failed_frames"] or 0 for d in done.values())
    if not bad:
        text = (f"On all {n} tracked frames compared ({names}) the RTL's position, its PSR "
                f"(the Q16.16 value of the PSR register, compared as an integer) and its "
                f"update decision equal those of `{RTL_REFERENCE}`, frame by frame.")
    else:
        k, d = next(iter(bad.items()))
        text = (f"The RTL does **not** equal the model on every frame: over {n} tracked "
                f"frames ({names}) the position differs on "
                f"{sum(d['rtl_model_position_mismatches'] for d in done.values())}, the PSR "
                f"on {sum(d['rtl_model_psr_mismatches'] for d in done.values())} and the "
                f"update decision on {sum(d['rtl_model_update_mismatches'] for d in done.values())}"
                f" frame(s), the first at frame {d['first_mismatch_frame']} of {k}.")
    if failed:
        text += f" On {failed} frame(s) the RTL gave no result (see the errors)."
    skipped = [k for k, d in chk["sequences"].items() if not d.get("compared_frames")]
    if skipped:
        text += f" Not compared: {', '.join(skipped)} (see the errors)."
    same = [k for k, d in done.items() if d.get("model_equals_main_run") is True]
    differ = [k for k, d in done.items() if d.get("model_equals_main_run") is False]
    if same:
        text += (f" The model's boxes on {', '.join(same)} are also the first boxes of "
                 f"`{RTL_REFERENCE}`'s run{'s' if len(same) > 1 else ''} on the whole "
                 f"sequence{'s' if len(same) > 1 else ''} in the tables above"
                 + (", so there the evaluated numbers are the hardware's." if not bad else "."))
    if differ:
        text += (f" Note: on {', '.join(differ)} the model's boxes differ from the first "
                 f"boxes of `{RTL_REFERENCE}`'s run on the whole sequence (another "
                 f"threshold or version of the model?), so there the check does not tie to "
                 f"the tables above.")
    return text


def rtl_cycles_text(results):
    """The cycles and rates sentence of the RTL check ("" without one)."""
    chk = results.get("rtl_check") or {}
    t = results["trackers"].get(RTL_NAME) or {}
    rows = [(k, d) for k, d in (chk.get("sequences") or {}).items() if d.get("cycles")]
    if not rows:
        return ""
    parts = []
    for k, d in rows:
        c, clocks = d["cycles"], d.get("frame_clocks")
        share = f", {100 * c['max'] / clocks:.1f} % of the {clocks:,} clocks of a frame " \
            f"period of the bench's {d['size'][0]}x{d['size'][1]} raster" if clocks else ""
        parts.append(f"{k}: {_cycles_text(c)} clocks{share}")
    sim = t.get("sim_fps")
    fits = all(d.get("frame_clocks") and d["cycles"]["max"] < d["frame_clocks"]
               for _, d in rows)
    small = any(d["size"][1] < 1080 for _, d in rows)
    text = ("The CYCLES register (clocks from the start to the end of a frame's processing) "
            "read " + "; ".join(parts) + ". " +
            (f"(Below 1080p the bench pads the vertical blanking to at least "
             f"{timing.MIN_FRAME_CLOCKS:,} clocks a frame so that a frame's processing fits in "
             f"it; 4K60 needs no padding.) " if small else "") +
            ("Processing ends within the frame period, and the PL tracks one frame per "
             "input frame, so the hardware's rate is that of its input: " if fits else
             "Processing does **not** always end within the frame period; at one frame per "
             "input frame the hardware's nominal rate is ") +
            f"{HW_CLOCK_HZ / 1e6:g} MHz / {HW_CYCLES_PER_FRAME:,} clocks = "
            f"{HW_FPS:.0f} fps for 3840x2160p60.")
    if sim:
        text += (f" The simulation ran at {_sim_speeds(t, sentence=True)} "
                 f"(Verilator, one process a sequence; the start-up column is the "
                 f"co-simulation's start and the PS's initialisation, plus the Verilator build "
                 f"when there was none yet for the frame size): the speed of the simulator on "
                 f"this machine, not of the design.")
    return text


def sweep_table(results):
    """One row per PSR threshold of the sweep (empty without one)."""
    sw = results.get("psr_sweep")
    if not sw:
        return ""
    head = ["PSR threshold", "all P@20 / AUC", "synthetic P@20 / AUC", "real (+uw) AUC",
            "occlusion AUC", "distractors AUC", "frames gated"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]

    def real_auc(e):
        # The real sequences and their underwater-ized copies, as one column.
        vals = [e["groups"][g]["auc"] for g in ("real", "real-uw")
                if g in e["groups"] and e["groups"][g]["auc"] is not None]
        return fmt(float(np.mean(vals))) if vals else "–"

    entries = []
    for k, e in sw["by_threshold"].items():
        if e.get("hold"):
            label = f"{e['threshold']:g} + hold position (what-if)"
        elif e["threshold"] == 0:
            label = "0 (gate off, `mosse4k-hw-nogate`)"
        elif e["threshold"] == sw["chosen"]:
            label = f"**{e['threshold']:g}** (chosen, `mosse4k-hw`)"
        else:
            label = f"{e['threshold']:g}"
        entries.append((label, e, e.get("gated_share")))
    for label, e, gated in entries:
        attr = e["attributes"]
        lines.append("| " + " | ".join([
            label, _cell(e["mean"]), _cell(e["groups"].get("synthetic")), real_auc(e),
            fmt(attr.get("occlusion", {}).get("auc")), fmt(attr.get("distractors", {}).get("auc")),
            "–" if gated is None else f"{100 * gated:.1f} %"]) + " |")
    return "\n".join(lines)


#: Tracker names of the reference table in the OTB folder's README.md.
_README_NAMES = {"opencv legacy mosse": "opencv-mosse", "opencv kcf": "opencv-kcf",
                 "opencv csrt": "opencv-csrt", "opencv mil": "opencv-mil",
                 "nanotrack": "nanotrack"}


def readme_reference(results):
    """Reference P@20 / AUC from the README.md next to the OTB sequences, if
    it has a ``| tracker | SEQ P@20 / AUC | ...`` table: ``{tracker: {seq:
    (p20, auc)}}`` (empty when there is none)."""
    readmes = {pathlib.Path(m["source"]["path"]).parent / "README.md"
               for m in results["sequences"].values() if m["source"].get("kind") == "otb"}
    out = {}
    for readme in sorted(readmes):
        try:
            lines = readme.read_text().splitlines()
        except OSError:
            continue
        head = None
        for line in lines:
            cells = [c.strip() for c in line.strip().strip("|").split("|")]
            if len(cells) < 2:
                head = None
                continue
            if cells[0].lower() == "tracker":
                head = [c.split(" P@20")[0].strip() for c in cells[1:]]
                continue
            if head is None or set(cells[0]) <= set("-: "):
                continue
            key = next((v for k, v in _README_NAMES.items() if cells[0].lower().startswith(k)),
                       None)
            if key is None:
                continue
            for seq, cell in zip(head, cells[1:]):
                try:
                    p20, auc = (float(x) for x in cell.split("/"))
                except ValueError:
                    continue
                out.setdefault(key, {})[seq] = (p20, auc)
    return out


def reference_table(results):
    """Our numbers for the peers on the real sequences next to the README's."""
    ref = readme_reference(results)
    rows = []
    for name, seqs in ref.items():
        t = results["trackers"].get(name)
        if not t or not t.get("available"):
            continue
        for seq, (p20, auc) in seqs.items():
            s = t["sequences"].get(seq)
            # The README's figures are over whole sequences.
            if s is None or results["sequences"][seq]["source"].get("max_frames"):
                continue
            rows.append(f"| `{name}` | {seq} | {_cell(s)} | {p20:.3f} / {auc:.3f} |")
    if not rows:
        return ""
    return "\n".join(["| tracker | sequence | this run P@20 / AUC | README P@20 / AUC |",
                      "|---|---|---|---|"] + rows)


def sweep_changes(results, min_delta=0.02):
    """Markdown bullets: per sweep row, the sequences whose AUC differs from
    the gate-off run by more than ``min_delta``."""
    sw = results.get("psr_sweep")
    if not sw or "0" not in sw["by_threshold"]:
        return "–"
    base = sw["by_threshold"]["0"]["sequences"]
    lines = []
    for key, e in sw["by_threshold"].items():
        if key == "0":
            continue
        moved = [(s, v["auc"] - base[s]["auc"]) for s, v in e["sequences"].items()
                 if s in base and abs(v["auc"] - base[s]["auc"]) > min_delta]
        text = ", ".join(f"{s} {d:+.3f}" for s, d in sorted(moved, key=lambda x: x[1]))
        lines.append(f"* {key.replace('+hold', ' + hold')}: {text or 'none'}")
    return "\n".join(lines)


def error_list(results):
    """The run's errors as bullets, their first lines only."""
    errs = results.get("errors") or []
    return "\n".join(f"* {e.splitlines()[0]}" for e in errs) if errs else "none"
