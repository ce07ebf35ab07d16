# SPDX-License-Identifier: BSD-2-Clause
"""The command line: ``python -m sim.eval``.

:func:`main` parses, runs and writes, and returns the results (the tests
call it); :func:`run` is the process entry point: it turns the outcome into
an exit status and environment errors into one line on stderr.
"""

import argparse
import dataclasses
import json
import os
import pathlib
import sys

from ..otb import find_sequences
from ..scenes import SUITE
from .protocol import (BIG_SUITE, BIG_TARGET_SIZE, COAST_PREFIX, COAST_SWEEP, DEFAULT_COAST_THRESHOLD, DEFAULT_NANOTRACK_DIR, DEFAULT_OUT, DEFAULT_PSR_THRESHOLD,
                       DEFAULT_SCALE_MARGIN, DEFAULT_SCALE_STEP, MARGIN_PREFIX, MARGIN_SWEEP,
                       DEFAULT_RTL_FRAMES, DEFAULT_RTL_SEQUENCES, HOLD_SWEEP, PSR_SWEEP,
                       RTL_NAME, RTL_REFERENCE)
from .registry import RTL_HARNESSES, TRACKERS, EvalOptions, coast_name, margin_name
from .report import write_docs, write_outputs
from .runner import merge_rtl_check, run_evaluation, run_rtl_check
from .sources import (SourceSpec, parse_rtl_item, resolve_rtl_sequences, spec_from_meta,
                      synthetic_config, synthetic_names)
from .tables import summary_table

__all__ = ["build_parser", "main", "run", "exit_status", "EvalError"]


class EvalError(RuntimeError):
    """An error of the environment (an unwritable output folder, a broken
    page template) that :func:`run` reports in one line."""


def _parse_scale(text):
    """``--scale NAME=F`` -> ``(NAME, F)`` with F in (0, 1]."""
    name, sep, val = text.partition("=")
    if not sep:
        raise argparse.ArgumentTypeError(f"--scale {text!r}: expected NAME=FACTOR")
    try:
        v = float(val)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--scale {text!r}: {val!r} is not a number") from None
    if not 0 < v <= 1:
        raise argparse.ArgumentTypeError(f"--scale {text!r}: factor must be in (0, 1]")
    return name, v


def build_parser():
    """The argument parser of ``python -m sim.eval``."""
    default = [n for n, s in TRACKERS.items() if s.default]
    ap = argparse.ArgumentParser(
        prog="python -m sim.eval",
        description="One-pass evaluation of the trackers on synthetic and OTB sequences.")
    ap.add_argument("--sequences", nargs="+", default=[], metavar="DIR",
                    help="OTB-layout folders (a sequence or a folder of sequences)")
    ap.add_argument("--synthetic", nargs="+", default=None, metavar="NAME",
                    help=f"synthetic sequences (default: the whole suite); known: "
                         f"{', '.join(synthetic_names())}")
    ap.add_argument("--no-synthetic", action="store_true", help="no synthetic sequences")
    ap.add_argument("--synthetic-big", nargs="*", default=None, metavar="NAME",
                    help=f"suite scenes also run with targets of {BIG_TARGET_SIZE} px (group "
                         f"synthetic-big, names NAME-big; default on full runs: "
                         f"{' '.join(BIG_SUITE)}; no values: none)")
    ap.add_argument("--trackers", nargs="+", default=None, metavar="NAME",
                    help=f"trackers (default: {' '.join(default)}); known: "
                         f"{', '.join(TRACKERS)}; {RTL_NAME} runs on the RTL check "
                         f"sequences only")
    ap.add_argument("--out", default=DEFAULT_OUT, help="output folder (default: build/eval)")
    ap.add_argument("--frames", type=int, default=None,
                    help="frames per sequence (synthetic: generated; OTB: the first N)")
    ap.add_argument("--width", type=int, default=None, help="synthetic frame width")
    ap.add_argument("--height", type=int, default=None, help="synthetic frame height")
    ap.add_argument("--seed-offset", type=int, default=0,
                    help="add to every synthetic sequence's seed (a fresh draw of the suite)")
    ap.add_argument("--quick", action="store_true",
                    help="fast preset: 30 frames, synthetic 1280x720, no PSR sweep "
                         "(explicit --frames/--width/--height win)")
    ap.add_argument("--underwaterize", action="store_true",
                    help="add underwater-ized copies (NAME-uw) of the OTB sequences")
    ap.add_argument("--uw-strength", type=float, default=1.0,
                    help="strength 0..2 of the underwater-ize transform (default 1)")
    ap.add_argument("--uw-water", choices=("green", "blue"), default="green")
    ap.add_argument("--nanotrack-dir", default=str(DEFAULT_NANOTRACK_DIR),
                    help="folder with NanoTrack's backbone.onnx and head.onnx "
                         "(default: <repo>/../shared/models/nanotrack)")
    ap.add_argument("--psr-threshold", type=float, default=DEFAULT_PSR_THRESHOLD,
                    help=f"PSR update gate of mosse4k-hw/-float/-rtl "
                         f"(default {DEFAULT_PSR_THRESHOLD:g})")
    ap.add_argument("--coast-threshold", type=float, default=DEFAULT_COAST_THRESHOLD,
                    help=f"occlusion hold (COAST_THRESHOLD) of mosse4k-hw/-float/-rtl; 0 never "
                         f"coasts (default {DEFAULT_COAST_THRESHOLD:g})")
    ap.add_argument("--scale-step", type=int, default=DEFAULT_SCALE_STEP,
                    help=f"scale search step (SCALE.step, 1/1024) of mosse4k-hw/-float/-rtl; 0 "
                         f"turns it off (default {DEFAULT_SCALE_STEP})")
    ap.add_argument("--scale-margin", type=float, default=DEFAULT_SCALE_MARGIN,
                    help=f"PSR a scale must gain over the current one (SCALE.margin; default "
                         f"{DEFAULT_SCALE_MARGIN:g})")
    _sweep_option(ap, "--margin-sweep", "M", "also run mosse4k-hw at these scale margins",
                  MARGIN_SWEEP)
    _sweep_option(ap, "--coast-sweep", "T", "also run mosse4k-hw at these coast thresholds",
                  COAST_SWEEP)
    _sweep_option(ap, "--psr-sweep", "T", "also run mosse4k-hw at these thresholds", PSR_SWEEP)
    _sweep_option(ap, "--psr-hold", "T", "what-if runs of mosse4k-hw that also hold the "
                  "position on gated frames", HOLD_SWEEP)
    ap.add_argument("--scale", type=_parse_scale, action="append", default=[],
                    metavar="NAME=F", help="run tracker NAME on frames downscaled by F per axis")
    ap.add_argument("--rtl-sequences", nargs="*", default=None, metavar="SEQ[:N]",
                    help=f"RTL check: run {RTL_NAME} and {RTL_REFERENCE} on the first N "
                         f"frames of these sequences (a sequence of the run, an OTB folder "
                         f"name among --sequences, or a synthetic name; default on full "
                         f"runs: {' '.join(DEFAULT_RTL_SEQUENCES)}; --quick or no values: "
                         f"none)")
    ap.add_argument("--rtl-harness", choices=RTL_HARNESSES, default=RTL_HARNESSES[0],
                    help="what runs mosse4k-rtl: cxx, the C++ Verilator harness in process "
                         "(default), or cocotb, the cocotb system bench")
    ap.add_argument("--rtl-frames", type=int, default=DEFAULT_RTL_FRAMES, metavar="N",
                    help=f"frames of an --rtl-sequences entry without [:N] "
                         f"(default {DEFAULT_RTL_FRAMES})")
    ap.add_argument("--jobs", type=int, default=os.cpu_count() or 1,
                    help="worker processes, one sequence each (default: all cores)")
    ap.add_argument("--docs", default=None, metavar="PATH",
                    help="also regenerate this markdown page (and copy the plots to its img/)")
    ap.add_argument("--from-results", default=None, metavar="JSON",
                    help="do not evaluate: redraw the plots, results.md and --docs from "
                         "this results.json of an earlier run")
    ap.add_argument("--rtl-merge", action="store_true",
                    help="with --from-results: run only the RTL check (--rtl-sequences) and "
                         "merge it into those results, written to --out")
    ap.add_argument("--no-progress", action="store_true", help="no progress bar")
    return ap



def _check_out(path):
    """Create the output folder now, so that an unusable ``--out`` fails
    before a long run instead of after it."""
    try:
        pathlib.Path(path).mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise EvalError(f"--out {path}: cannot create the output folder: "
                        f"{e.strerror or e}") from None
    if not os.access(path, os.W_OK):
        raise EvalError(f"--out {path}: the output folder is not writable")


def _check_args(ap, a):
    """Argument errors (argparse's exit 2 with the usage)."""
    if a.rtl_frames < 2:
        ap.error(f"--rtl-frames {a.rtl_frames}: need at least 2")
    if a.rtl_merge and not a.from_results:
        ap.error("--rtl-merge needs --from-results JSON (the results to merge into)")
    bad = [t for t in a.trackers
           if t not in TRACKERS and not t.startswith((COAST_PREFIX, MARGIN_PREFIX))]
    if bad:
        ap.error(f"unknown tracker(s) {', '.join(bad)}; known: {', '.join(TRACKERS)}")
    for name, _ in a.scale:
        if name not in TRACKERS:
            ap.error(f"--scale: unknown tracker {name!r}; known: {', '.join(TRACKERS)}")
    if a.frames is not None and a.frames < 2:
        ap.error(f"--frames {a.frames}: need at least 2 (one to initialise, one to track)")
    if a.jobs < 1:
        ap.error(f"--jobs {a.jobs} must be >= 1")
    if a.psr_threshold < 0:
        ap.error(f"--psr-threshold {a.psr_threshold} must be >= 0")
    if not 0 <= a.scale_step <= 255 or a.scale_margin < 0 or any(
            t < 0 for t in a.margin_sweep or ()):
        ap.error("--scale-step must be in 0..255, --scale-margin and --margin-sweep >= 0")
    if a.coast_threshold < 0 or any(t < 0 for t in a.coast_sweep or ()):
        ap.error("--coast-threshold/--coast-sweep thresholds must be >= 0")
    if not 0 <= a.uw_strength <= 2:
        ap.error(f"--uw-strength {a.uw_strength} must be in 0..2")


def _build_specs(ap, a, frames, width, height):
    """The sequences of the run (unique names) and the OTB folders."""
    specs, names = [], set()

    def unique(name):
        # Two folders of the same name (Car4 in two roots) get Car4, Car4#2.
        base, i = name, 2
        while name in names:
            name, i = f"{base}#{i}", i + 1
        names.add(name)
        return name

    if not a.no_synthetic:
        for nm in (a.synthetic or list(SUITE)):
            try:
                cfg = synthetic_config(nm, frames, width, height, a.seed_offset)
            except (TypeError, ValueError) as e:
                ap.error(str(e))
            specs.append(SourceSpec(unique(cfg.name), "synthetic", config=cfg))
    # the big-target group: by default on full runs of the whole suite
    big = a.synthetic_big if a.synthetic_big is not None else (
        () if a.quick or a.synthetic or a.no_synthetic else BIG_SUITE)
    for nm in big:
        try:
            cfg = synthetic_config(nm, frames, width, height, a.seed_offset)
            cfg = dataclasses.replace(cfg, name=f"{nm}-big", target_size=BIG_TARGET_SIZE)
        except (TypeError, ValueError) as e:
            ap.error(f"--synthetic-big {nm}: {e}")
        specs.append(SourceSpec(unique(cfg.name), "synthetic", config=cfg, big=True))
    otb = [pathlib.Path(p) for p in find_sequences(a.sequences)]
    for p in otb:
        specs.append(SourceSpec(unique(p.name), "otb", path=str(p), max_frames=frames))
    if a.underwaterize:
        if not otb:
            print("--underwaterize: no OTB sequences given (--sequences)", file=sys.stderr)
        for p in otb:
            specs.append(SourceSpec(unique(f"{p.name}-uw"), "otb-uw", path=str(p),
                                    max_frames=frames, uw_strength=a.uw_strength,
                                    uw_water=a.uw_water))
    if not specs:
        ap.error("no sequences: give --sequences DIR or drop --no-synthetic")
    return specs, otb


def _sweep_option(ap, flag, metavar, what, full_run):
    """A sweep's option: values, none, or (absent) ``full_run`` on full runs."""
    ap.add_argument(flag, type=float, nargs="*", default=None, metavar=metavar,
                    help=f"{what} (default on full runs: "
                         f"{' '.join(f'{t:g}' for t in full_run)}; no values: none)")


def _swept(a, given, full_run):
    """A sweep's values: those given, else ``full_run`` unless ``--quick``."""
    return given if given is not None else (() if a.quick else full_run)


def _variant_rows(a, trackers):
    """The coast and margin sweep rows (``mosse4k-hw@coast=T``,
    ``mosse4k-hw@margin=M``) not already in ``trackers``, the chosen values
    being ``mosse4k-hw`` itself."""
    rows = []
    for given, full_run, chosen, name in (
            (a.coast_sweep, COAST_SWEEP, a.coast_threshold, coast_name),
            (a.margin_sweep, MARGIN_SWEEP, a.scale_margin, margin_name)):
        rows += [name(t) for t in _swept(a, given, full_run)
                 if t != chosen and name(t) not in trackers + rows]
    return rows


def _sweep(ap, a, trackers):
    """The extra ``(threshold, hold)`` runs of the PSR sweep."""
    thresholds = _swept(a, a.psr_sweep, PSR_SWEEP)
    holds = _swept(a, a.psr_hold, HOLD_SWEEP)
    if any(t < 0 for t in list(thresholds) + list(holds)):
        ap.error("--psr-sweep/--psr-hold thresholds must be >= 0")
    # The registered trackers already are the sweep's 0 and chosen rows.
    reuse = {0.0: "mosse4k-hw-nogate", a.psr_threshold: "mosse4k-hw"}
    return [(t, False) for t in thresholds if reuse.get(t) not in trackers] + \
        [(t, True) for t in holds if t > 0]


def main(argv=None):
    """Parse ``argv``, evaluate (or redraw ``--from-results``) and write the
    outputs.

    Returns
    -------
    dict
        The results.

    Raises
    ------
    SystemExit
        An argument error (status 2, argparse's message).
    EvalError
        The outputs cannot be written (the message names what).
    """
    ap = build_parser()
    a = ap.parse_args(argv)
    explicit_trackers = a.trackers is not None
    if a.trackers is None:
        a.trackers = [n for n, s in TRACKERS.items() if s.default]
    rtl_items = a.rtl_sequences if a.rtl_sequences is not None else (
        [] if a.quick else list(DEFAULT_RTL_SEQUENCES))
    try:
        for item in rtl_items:
            parse_rtl_item(item, a.rtl_frames)
    except ValueError as e:
        ap.error(str(e))
    _check_args(ap, a)
    _check_out(a.out)
    if a.from_results:
        try:
            results = json.loads(pathlib.Path(a.from_results).read_text())
        except (OSError, ValueError) as e:
            ap.error(f"--from-results {a.from_results}: {e}")
        if a.rtl_merge:
            _merge_from_args(results, a, rtl_items, argv)
        return _write_all(results, a)
    trackers = list(dict.fromkeys(a.trackers))
    if RTL_NAME in trackers and not rtl_items:
        trackers.remove(RTL_NAME)
        if explicit_trackers:
            print(f"{RTL_NAME}: no RTL check sequences (--rtl-sequences; none by default "
                  f"with --quick), not run", file=sys.stderr)
    frames, width, height = a.frames, a.width, a.height
    if a.quick:
        frames = frames or 30
        if width is None and height is None:
            width, height = 1280, 720
    sweep = _sweep(ap, a, trackers)
    trackers += _variant_rows(a, trackers)
    specs, otb = _build_specs(ap, a, frames, width, height)
    jobs = min(a.jobs, len(specs))
    cpu = os.cpu_count() or 1
    opts = EvalOptions(psr_threshold=a.psr_threshold, nanotrack_dir=a.nanotrack_dir,
                       coast_threshold=a.coast_threshold, scales=tuple(a.scale),
                       scale_step=a.scale_step, scale_margin=a.scale_margin,
                       cv_threads=(max(1, cpu // jobs) if jobs > 1 else None),
                       rtl_harness=a.rtl_harness)
    rtl_specs, rtl_errors = [], []
    if RTL_NAME in trackers:
        rtl_specs, rtl_errors = resolve_rtl_sequences(rtl_items, specs, otb, a.rtl_frames,
                                                      width, height, a.seed_offset)
    results = run_evaluation(specs, trackers, opts,
                             jobs=min(a.jobs, len(specs) + len(rtl_specs)), sweep=sweep,
                             progress=not a.no_progress, rtl_specs=rtl_specs,
                             rtl_errors=rtl_errors)
    results["run"]["argv"] = list(sys.argv[1:] if argv is None else argv)
    return _write_all(results, a)


def _merge_from_args(results, a, rtl_items, argv):
    """``--from-results JSON --rtl-merge``: run the RTL check on sequences
    resolved against the saved run (same sources, same PSR threshold) and
    merge it into ``results``."""
    run = results.get("run", {})
    saved = [sp for sp in (spec_from_meta(k, m) for k, m in results["sequences"].items()
                           if m.get("evaluated")) if sp is not None]
    otb = [pathlib.Path(p) for p in find_sequences(a.sequences)]
    # The threshold of the saved run, so that the reference is its mosse4k-hw.
    thr = run.get("psr_threshold", a.psr_threshold)
    opts = EvalOptions(psr_threshold=thr, nanotrack_dir=a.nanotrack_dir,
                       coast_threshold=run.get("coast_threshold", a.coast_threshold),
                       scale_step=run.get("scale_step", a.scale_step),
                       scale_margin=run.get("scale_margin", a.scale_margin),
                       rtl_harness=a.rtl_harness)
    specs, errors = resolve_rtl_sequences(rtl_items, saved, otb, a.rtl_frames, a.width,
                                          a.height, a.seed_offset)
    entry, check = run_rtl_check(specs, opts, jobs=max(1, min(a.jobs, len(specs))),
                                 progress=not a.no_progress, rtl_errors=errors,
                                 main_trackers=results["trackers"])
    merge_rtl_check(results, entry, check, list(sys.argv[1:] if argv is None else argv))
    return results


def _write_all(results, a):
    """Write the outputs (and ``--docs``) and print the summary; returns ``results``."""
    out = pathlib.Path(a.out)
    try:
        files = write_outputs(results, out)
        if a.docs:
            write_docs(results, out, a.docs)
    except OSError as e:
        raise EvalError(f"cannot write the outputs: {e.filename or ''}: "
                        f"{e.strerror or e}") from None
    except KeyError as e:
        raise EvalError(f"{a.docs}: {e.args[0]}") from None
    print(summary_table(results))
    for seq in results.get("sequences", {}).values():
        for w in seq.get("warnings", ()):
            print(f"warning: {w}", file=sys.stderr)
    for e in results["errors"]:
        print(f"error: {e.splitlines()[0]}", file=sys.stderr)
    print(f"wrote {out / 'results.json'}, {out / 'results.md'} and {len(files)} plots"
          + (f"; {a.docs}" if a.docs else ""))
    return results


def exit_status(results):
    """``(status, message)`` of a run: 0 and None when nothing failed, else
    1 and a one-line summary (every sequence failed; or the number of
    failed sequences, unavailable trackers and errors)."""
    seqs = results.get("sequences", {})
    failed = [n for n, m in seqs.items() if not m.get("evaluated")]
    if seqs and len(failed) == len(seqs):
        return 1, f"every sequence failed ({len(seqs)} of {len(seqs)}); nothing was scored"
    errors = results.get("errors") or []
    if not errors:
        return 0, None
    down = [n for n, t in results.get("trackers", {}).items() if not t.get("available")]
    parts = [f"{len(failed)} of {len(seqs)} sequence(s) failed"] if failed else []
    if down:
        parts.append(f"{len(down)} tracker(s) not run ({', '.join(down)})")
    parts.append(f"{len(errors)} error(s) recorded (listed above)")
    return 1, "; ".join(parts)


def run(argv=None):
    """The process entry point: :func:`main`, then the exit status of
    :func:`exit_status`; environment errors are one line on stderr."""
    try:
        results = main(argv)
    except EvalError as e:
        print(f"python -m sim.eval: error: {e}", file=sys.stderr)
        return 2
    status, message = exit_status(results)
    if message:
        print(f"python -m sim.eval: {message}", file=sys.stderr)
    return status
