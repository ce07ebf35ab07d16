# SPDX-License-Identifier: BSD-2-Clause
"""``make eval``: one-pass evaluation (OPE) of the hardware tracker against
correlation-filter and Siamese peers, on synthetic underwater 4K video and on
real sequences in OTB layout (optionally "underwater-ized").

``python -m sim.eval [--sequences DIR ...] [--synthetic NAME ... | --no-synthetic]
[--trackers NAME ...] [--out DIR] [--frames N] [--width W --height H] [--quick]
[--underwaterize] [--nanotrack-dir DIR] [--psr-threshold T] [--psr-sweep T ...]
[--psr-hold T ...] [--scale NAME=F] [--rtl-sequences SEQ[:N] ...] [--rtl-frames N]
[--jobs N] [--docs PATH] [--from-results JSON [--rtl-merge]]``

``make eval`` runs the whole suite at 4K, the two real sequences and their
underwater-ized copies (about half an hour on 2 cores) plus the RTL check;
``--quick`` is a minute-scale preset; ``--from-results`` redraws the plots,
tables and docs page of an earlier run without evaluating again, and with
``--rtl-merge`` runs only the RTL check and merges it into those results.
The exit status is 0 when nothing failed, 1 when a sequence or a tracker
failed (a one-line summary on stderr; every sequence failing says so) and 2
for a usage or environment error (one line, e.g. an unwritable ``--out``).

The package, one job a module:

* :mod:`~sim.eval.protocol`: the constants (the hardware's rate, the PSR
  gate, the RTL check, the groups);
* :mod:`~sim.eval.adapters`: the common tracker interface;
* :mod:`~sim.eval.registry`: :data:`TRACKERS` and their builders;
* :mod:`~sim.eval.sources`: synthetic, OTB and underwater-ized sequences;
* :mod:`~sim.eval.runner`: running trackers over sequences, in workers;
* :mod:`~sim.eval.scoring`, :mod:`~sim.eval.aggregate`: results.json;
* :mod:`~sim.eval.rtlcheck`: ``mosse4k-rtl`` against ``mosse4k-hw``;
* :mod:`~sim.eval.plots`, :mod:`~sim.eval.tables`: figures and tables;
* :mod:`~sim.eval.facts`, :mod:`~sim.eval.report` and
  ``report_template.md``: results.md and docs/evaluation.md;
* :mod:`~sim.eval.cli`: the command line.

The RTL check
-------------
``mosse4k-rtl`` (the emitted Verilog under Verilator in the C++ harness,
:class:`sim.cosim.cxx_run.CxxTracker`; ``--rtl-harness cocotb`` takes the cocotb
bench, :class:`sim.cosim.rtl_run.RtlTracker`) simulates every clock of every frame
(2.5 M clocks a 4K frame), so it never runs on the evaluation's sequences. It runs on the short *RTL check* sequences
(``--rtl-sequences``, default :data:`DEFAULT_RTL_SEQUENCES`), each a separate
entry named ``NAME[:N]`` on which ``mosse4k-hw`` runs too, on the same
frames, as the reference. results.json gets ``rtl_check`` (per sequence:
``rtl_model_position_mismatches``, ``rtl_model_psr_mismatches``,
``rtl_model_update_mismatches``, the RTL's ``cycles_per_frame`` from
``.last.cycles`` and both trackers' scores) and a ``mosse4k-rtl`` tracker
entry scored on those sequences only (``check_only``: it takes no part in
the means, ranks and plots of the other trackers). Its FPS is the speed of
the simulation; the hardware's rate is :data:`HW_FPS`.

Protocol
--------
* Every tracker is initialised on the frame-1 ground truth and runs once
  over the sequence (no re-initialisation).
* Every frame is scored, frame 1 included with the ground-truth box as the
  prediction (the OTB toolkit's convention: the tracker's frame-1 output is
  its initial box). Metrics are those of :mod:`sim.metrics`: P@20 (share of
  frames with centre error <= 20 px) and success AUC (21 IoU thresholds).
* A tracker that reports failure (``ok == False``), returns a degenerate box
  or raises keeps its last box for that frame and the frame counts as a
  failure. A tracker whose ``init`` fails keeps the initial box throughout
  (every later frame a failure), so every tracker is averaged over the same
  sequences.
* MOSSE trackers report the initial box size centred on the tracked centre
  (ours do by construction; OpenCV's MOSSE is re-centred here, since its
  integer box would otherwise round the size).
* All trackers see the same frames: each frame is generated (or read) once
  and fed to every tracker in turn. A tracker may be configured to run on a
  downscaled copy (``--scale NAME=F``); its boxes are scaled to its
  resolution and its output scaled back, and the resolution it saw is
  recorded. By default every tracker sees the native resolution (see
  :data:`DEFAULT_SCALES` for the measurement behind that).
* FPS is frames over the tracker's own time (``init`` + ``update`` calls);
  frame generation, JPEG decoding, the RGB->BGR conversion OpenCV trackers
  need and any downscaling are excluded, like a camera pipeline delivering
  the format. The mean FPS of a tracker is its total frames over its total
  time. Our Python models' FPS is the speed of the *model*; the hardware's
  rate is :data:`HW_FPS`.

Outputs in ``--out`` (default ``build/eval``): ``results.json``,
``results.md`` and the plots (``overall.png``, ``synthetic.png``,
``real.png``, ``attr_<attribute>.png``, ``speed.png``). ``--docs PATH``
regenerates ``docs/evaluation.md`` from the run and copies the plots to
``docs/img/eval_*.png``.
"""

from .adapters import TrackerAdapter, TrackerUnavailable
from .aggregate import aggregate, available_trackers, evaluated_sequences
from .cli import build_parser, exit_status, main, run
from .facts import Facts
from .protocol import (COAST_SWEEP, DEFAULT_COAST_THRESHOLD, DEFAULT_PSR_THRESHOLD,
                       DEFAULT_RTL_SEQUENCES, HW_CLOCK_HZ, HW_CYCLES_PER_FRAME, HW_FPS,
                       HW_FPS_KEY, MARGIN_SWEEP, PSR_SWEEP, DEFAULT_SCALE_MARGIN,
                       DEFAULT_SCALE_STEP, BIG_SUITE, BIG_TARGET_SIZE)
from .registry import DEFAULT_SCALES, TRACKERS, EvalOptions, TrackerSpec, build_tracker, \
    check_tracker
from .report import render_docs, render_markdown, write_docs, write_outputs
from .runner import evaluate_sequence, merge_rtl_check, run_evaluation, run_rtl_check
from .sources import SourceSpec, parse_rtl_item, resolve_rtl_sequences
from .tables import rtl_summary, summary_table

__all__ = ["HW_CLOCK_HZ", "HW_CYCLES_PER_FRAME", "HW_FPS", "HW_FPS_KEY", "DEFAULT_PSR_THRESHOLD",
           "PSR_SWEEP", "DEFAULT_COAST_THRESHOLD", "COAST_SWEEP", "DEFAULT_SCALE_STEP",
           "DEFAULT_SCALE_MARGIN", "MARGIN_SWEEP", "BIG_SUITE", "BIG_TARGET_SIZE", "TRACKERS", "DEFAULT_SCALES", "DEFAULT_RTL_SEQUENCES",
           "TrackerAdapter", "TrackerUnavailable", "TrackerSpec", "EvalOptions", "SourceSpec",
           "Facts", "aggregate", "available_trackers", "evaluated_sequences",
           "build_tracker", "check_tracker", "evaluate_sequence", "run_evaluation",
           "run_rtl_check", "merge_rtl_check", "parse_rtl_item", "resolve_rtl_sequences",
           "write_outputs", "write_docs", "render_markdown", "render_docs", "rtl_summary",
           "summary_table", "build_parser", "main", "run", "exit_status"]
