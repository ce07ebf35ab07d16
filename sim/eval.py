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

The RTL check
-------------
``mosse4k-rtl`` (the emitted Verilog under Verilator, :class:`sim.cosim.rtl_run.
RtlTracker`) takes seconds (360x240) to 40 s (4K) a frame, so it never runs on the
evaluation's sequences. It runs on the short *RTL check* sequences
(``--rtl-sequences``, default :data:`DEFAULT_RTL_SEQUENCES`: Car4's first 40
frames and the suite's reef_haze at 4K, first 8 frames), each a separate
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

import argparse
import dataclasses
import datetime
import importlib
import json
import math
import multiprocessing as mp
import os
import pathlib
import platform
import queue as queue_mod
import shutil
import sys
import time
import traceback
import zlib
from dataclasses import dataclass

import cv2
import numpy as np

from .metrics import PRECISION_THRESHOLDS, SUCCESS_THRESHOLDS, evaluate
from .otb import OtbSequence, SequenceError, find_sequences
from .scenes import ATTRIBUTES, SUITE, Scene, SceneConfig, easy_suite
from .underwater import DEFAULT_ATTRIBUTES as UW_ATTRIBUTES
from .underwater import UnderwaterSequence

__all__ = ["HW_CLOCK_HZ", "HW_CYCLES_PER_FRAME", "HW_FPS", "DEFAULT_PSR_THRESHOLD",
           "PSR_SWEEP", "TRACKERS", "DEFAULT_SCALES", "DEFAULT_RTL_SEQUENCES",
           "TrackerAdapter", "TrackerUnavailable", "TrackerSpec", "EvalOptions", "SourceSpec",
           "build_tracker", "evaluate_sequence", "run_evaluation", "run_rtl_check",
           "merge_rtl_check", "write_outputs", "render_markdown", "render_docs", "main"]

REPO = pathlib.Path(__file__).resolve().parents[1]
SHARED = REPO.parent / "shared"
DEFAULT_NANOTRACK_DIR = SHARED / "models" / "nanotrack"
DEFAULT_OUT = "build/eval"

# ----------------------------------------------------------------------------
# the hardware's frame rate: the one place these constants live
# ----------------------------------------------------------------------------

#: PL clock of the video pipeline (Hz): the 4K60 pixel clock (594 MHz) over
#: the 4 pixels the stream carries per clock.
HW_CLOCK_HZ = 148.5e6
#: Clock cycles per 4K60 frame: the CTA-861 3840x2160p60 raster is 4400 x
#: 2250 pixel clocks with blanking, 9 900 000 / 4 pixels a clock. The PL
#: processes one frame per input frame, so this is the input frame time.
HW_CYCLES_PER_FRAME = 2_475_000
#: Frames per second of the hardware at :data:`HW_CLOCK_HZ`: 60.
HW_FPS = HW_CLOCK_HZ / HW_CYCLES_PER_FRAME
HW_FPS_KEY = "hw_fps_at_148_5mhz"

# ----------------------------------------------------------------------------
# the PSR update gate
# ----------------------------------------------------------------------------

#: PSR threshold of ``mosse4k-hw`` (and ``mosse4k-float``): the filter is
#: not updated on frames whose PSR is below it. Chosen by sweeping 3..15 on
#: the synthetic suite and on a fresh draw of it (``--seed-offset 1000``):
#: 4 is the only threshold that lost no AUC on either draw. Higher ones
#: gate ordinary frames too and, worse, can freeze a lost tracker for good
#: (the window still moves on gated frames, the PSR stays low, the filter
#: is never updated again); ``docs/evaluation.md`` shows the sweep of the
#: run.
DEFAULT_PSR_THRESHOLD = 4.0
#: Thresholds a full run also evaluates (as ``mosse4k-hw@psr=T``, reported
#: under ``psr_sweep`` in results.json; 0 is ``mosse4k-hw-nogate``, the
#: chosen one ``mosse4k-hw``).
PSR_SWEEP = (3.0, 5.0, 6.0, 7.0, 8.0, 10.0, 12.0)
#: What-if thresholds run with the position also held on gated frames
#: (``mosse4k-hw@psr=T+hold``): not the hardware, a measured hint for it.
HOLD_SWEEP = (4.0, 6.0)
SWEEP_PREFIX = "mosse4k-hw@psr="
HOLD_SUFFIX = "+hold"

#: Attributes of the per-attribute plots (the scene generator's names).
PLOT_ATTRIBUTES = tuple(ATTRIBUTES)
#: OTB attribute codes (attributes.txt) mapped to the scene names; other
#: names are kept as they are.
OTB_ATTRIBUTE_ALIASES = {"occ": "occlusion", "mb": "blur", "motion_blur": "blur",
                         "color_cast": "colour_cast", "colourcast": "colour_cast",
                         "lowcontrast": "low_contrast", "shake": "camera_shake",
                         "camerashake": "camera_shake", "snow": "marine_snow"}

# ----------------------------------------------------------------------------
# the RTL check
# ----------------------------------------------------------------------------

RTL_NAME = "mosse4k-rtl"
#: The tracker the RTL is compared with, frame by frame, on the same frames.
RTL_REFERENCE = "mosse4k-hw"
#: RTL check sequences of a full run, ``NAME[:N]`` (the first N frames of an
#: OTB sequence among ``--sequences`` or of a synthetic suite sequence at the
#: run's frame size). Measured here on Verilator, one core each: at 4K a
#: start-up (co-simulation start, the PS's initialisation over the first
#: frames) of about 3 minutes, then about 40 s a frame (the first tracked
#: one about 20 s); Car4's 360x240 frames (a 300 k-clock raster) take
#: seconds; once per frame size a Verilator build of 2-5 minutes comes on
#: top (kept in ``build/cocotb/serve_<W>x<H>/``). So reef_haze[:8] takes
#: about 8 minutes, Car4[:40] fewer, the two in parallel with ``--jobs 2``.
DEFAULT_RTL_SEQUENCES = ("Car4[:40]", "reef_haze[:8]")
#: Frames of an ``--rtl-sequences`` entry given without ``[:N]``.
DEFAULT_RTL_FRAMES = 40

GROUPS = ("synthetic", "real", "real-uw")
GROUP_TITLES = {"synthetic": "synthetic underwater 4K suite", "real": "real (OTB)",
                "real-uw": "real, underwater-ized"}


# ----------------------------------------------------------------------------
# the common tracker interface
# ----------------------------------------------------------------------------

class TrackerUnavailable(RuntimeError):
    """A tracker that cannot be built here (a missing module or weights file);
    the message says what is missing."""


def convert(frame_rgb, colour="rgb", scale=1.0):
    """A frame as a tracker takes it: downscaled by ``scale`` per axis
    (INTER_AREA, which averages like a camera's binning) and in ``colour``
    order (``"rgb"`` or ``"bgr"``)."""
    img = frame_rgb
    if scale != 1.0:
        h, w = img.shape[:2]
        img = cv2.resize(img, (max(1, int(round(w * scale))), max(1, int(round(h * scale)))),
                         interpolation=cv2.INTER_AREA)
    if colour == "bgr":
        img = cv2.cvtColor(img, cv2.COLOR_RGB2BGR)
    return img


class TrackerAdapter:
    """One tracker behind one interface.

    ``init(frame_rgb, box)`` and ``update(frame_rgb) -> (ok, box)`` take
    RGB uint8 frames and float ``(x, y, w, h)`` boxes in the frame's
    coordinates. Subclasses implement ``init_native`` / ``update_native`` on
    the frame as the tracker wants it (:meth:`prepare`: colour order,
    scale) and in its box convention; the evaluation calls those directly on
    a per-frame shared copy, so conversions stay out of the tracker's time.

    Parameters
    ----------
    name : str
    scale : float
        Per-axis downscale of the frames the tracker sees (1 = native).
    """

    colour = "rgb"          # channel order of the frames the tracker takes
    integer_boxes = False   # OpenCV trackers take cv::Rect (ints)
    fatal_errors = False    # an update error ends the run (the RTL: no recovery)
    fixed_size = False      # report the initial size centred on the tracked centre
    psr_scale = None        # our trackers: factor of .last.psr to a float PSR

    def __init__(self, name, scale=1.0):
        if not (isinstance(scale, (int, float)) and 0 < scale <= 1):
            raise ValueError(f"{name}: scale {scale!r} must be in (0, 1]")
        self.name = name
        self.scale = float(scale)
        self.sx = self.sy = 1.0
        self.size0 = None
        self.psr = []
        self.gated = 0

    @property
    def input_key(self):
        return (self.colour, self.scale)

    def prepare(self, frame_rgb):
        return convert(frame_rgb, self.colour, self.scale)

    def begin(self, full_shape, native_shape, box):
        """Set the coordinate maps; returns ``box`` in the tracker's frame."""
        self.sx = native_shape[1] / full_shape[1]
        self.sy = native_shape[0] / full_shape[0]
        x, y, w, h = (float(v) for v in box)
        self.size0 = (w, h)
        b = (x * self.sx, y * self.sy, w * self.sx, h * self.sy)
        if self.integer_boxes:
            b = (int(round(b[0])), int(round(b[1])), max(1, int(round(b[2]))),
                 max(1, int(round(b[3]))))
        return b

    def to_frame(self, box):
        """A native box back in full-frame float coordinates."""
        x, y, w, h = (float(v) for v in box)
        if self.fixed_size:
            cx, cy = (x + w / 2) / self.sx, (y + h / 2) / self.sy
            w0, h0 = self.size0
            return (cx - w0 / 2, cy - h0 / 2, w0, h0)
        return (x / self.sx, y / self.sy, w / self.sx, h / self.sy)

    def init(self, frame_rgb, box):
        img = self.prepare(frame_rgb)
        self.init_native(img, self.begin(frame_rgb.shape, img.shape, box))
        return self

    def update(self, frame_rgb):
        ok, b = self.update_native(self.prepare(frame_rgb))
        return bool(ok), (self.to_frame(b) if ok else None)

    def init_native(self, img, box):
        raise NotImplementedError

    def update_native(self, img):
        raise NotImplementedError

    def close(self):
        """Release what the tracker holds (processes, files); idempotent."""

    def extras(self):
        """Tracker-specific figures for results.json."""
        if self.psr_scale is None:
            return {}
        return dict(gated_frames=self.gated,
                    psr=[round(v, 3) for v in self.psr],
                    mean_psr=(float(np.mean(self.psr)) if self.psr else None))


class ModelAdapter(TrackerAdapter):
    """Our trackers (bit-exact model, float reference, RTL): RGB frames,
    float boxes, ``update`` always succeeds; the PSR and the update gate
    are read from ``tracker.last``.

    ``hold`` (what-if, bit-exact model only): on a gated frame the position
    is put back to the previous one, as if the hardware also froze the
    window while the PSR is low.

    With ``raw`` set (the RTL check), every update also records ``steps``:
    per tracked frame the PSR as the tracker gives it (Q16.16 integers for
    the model and the RTL), the update flag and ``.last.cycles``, or None
    for a frame whose update raised.
    """

    def __init__(self, name, tracker, psr_scale=1.0, scale=1.0, hold=False):
        super().__init__(name, scale)
        self.tracker = tracker
        self.psr_scale = psr_scale
        self.hold = hold
        self.raw = False
        self.steps = []

    def init_native(self, img, box):
        self.tracker.init(img, box)

    def close(self):
        close = getattr(self.tracker, "close", None)
        if callable(close):
            close()

    def extras(self):
        d = super().extras()
        if self.raw:
            d["steps"] = self.steps
        return d

    def update_native(self, img):
        prev = getattr(self.tracker, "pos", None)
        if self.raw:
            self.steps.append(None)
        ok, box = self.tracker.update(img)
        last = getattr(self.tracker, "last", None)
        if self.raw and last is not None:
            psr = getattr(last, "psr", None)
            cycles = getattr(last, "cycles", None)
            self.steps[-1] = dict(
                psr=(int(psr) if isinstance(psr, (int, np.integer)) else psr),
                updated=getattr(last, "updated", None),
                cycles=(int(cycles) if cycles is not None else None))
        if last is not None:
            if getattr(last, "psr", None) is not None:
                self.psr.append(float(last.psr) * self.psr_scale)
            if getattr(last, "updated", True) is False:
                self.gated += 1
                if self.hold:
                    self.tracker.pos = prev
                    x, y = prev
                    w, h = self.tracker.size
                    box = (x - w / 2, y - h / 2, w, h)
        return ok, box


class OpenCvAdapter(TrackerAdapter):
    """An OpenCV tracker: BGR frames, integer boxes."""

    colour = "bgr"
    integer_boxes = True

    def __init__(self, name, create, scale=1.0, fixed_size=False):
        super().__init__(name, scale)
        self.create = create
        self.tracker = create()
        self.fixed_size = fixed_size

    def init_native(self, img, box):
        if self.tracker.init(img, tuple(int(v) for v in box)) is False:
            raise RuntimeError(f"{self.name}: init returned False for box {box}")

    def update_native(self, img):
        ok, box = self.tracker.update(img)
        return bool(ok), tuple(float(v) for v in box)


# ----------------------------------------------------------------------------
# the registry
# ----------------------------------------------------------------------------

@dataclass(frozen=True)
class EvalOptions:
    """Settings every tracker build sees (picklable, sent to the workers).

    Parameters
    ----------
    psr_threshold : float
        Update gate of ``mosse4k-hw``, ``mosse4k-float`` and ``mosse4k-rtl``.
    nanotrack_dir : str
        Folder holding NanoTrack's ``backbone.onnx`` and ``head.onnx``.
    scales : tuple of (name, scale)
        Per-tracker downscale overrides.
    cv_threads : int or None
        ``cv2.setNumThreads`` in the workers (None: OpenCV's default).
    """
    psr_threshold: float = DEFAULT_PSR_THRESHOLD
    nanotrack_dir: str = str(DEFAULT_NANOTRACK_DIR)
    scales: tuple = ()
    cv_threads: int = None

    def scale_of(self, name):
        over = dict(self.scales)
        if name in over:
            return over[name]
        base = name.split("@")[0]
        return over.get(base, DEFAULT_SCALES.get(base, 1.0))


RTL_MISSING = "mosse4k-rtl needs the RTL co-simulation (sim/cosim/rtl_run.py), not built yet"


def _rtl_class():
    try:
        mod = importlib.import_module("sim.cosim.rtl_run")
    except ModuleNotFoundError as e:
        if e.name in ("sim.cosim.rtl_run", "sim"):
            raise TrackerUnavailable(RTL_MISSING) from None
        raise TrackerUnavailable(f"mosse4k-rtl: sim/cosim/rtl_run.py does not import: {e}") from None
    except Exception as e:      # a broken module is as unusable as a missing one
        raise TrackerUnavailable(f"mosse4k-rtl: sim/cosim/rtl_run.py does not import: "
                                 f"{type(e).__name__}: {e}") from None
    cls = getattr(mod, "RtlTracker", None)
    if cls is None:
        raise TrackerUnavailable(f"{RTL_MISSING} (sim/cosim/rtl_run.py has no RtlTracker class)")
    try:
        from rtl.flow.simulators import have_simulator
        have = have_simulator("verilator")
    except Exception as e:
        raise TrackerUnavailable(f"mosse4k-rtl: the cocotb harness does not import: "
                                 f"{type(e).__name__}: {e}") from None
    if not have:
        raise TrackerUnavailable("mosse4k-rtl: Verilator is not installed (the `verilator` "
                                 "package of pyproject.toml)")
    return cls


def _nanotrack_files(opts):
    d = pathlib.Path(opts.nanotrack_dir)
    files = {"backbone": d / "backbone.onnx", "neckhead": d / "head.onnx"}
    missing = [str(p) for p in files.values() if not p.is_file()]
    if missing:
        raise TrackerUnavailable(
            f"nanotrack: missing weights {', '.join(missing)} (NanoTrack v2 ONNX files; "
            f"pass --nanotrack-dir DIR holding backbone.onnx and head.onnx)")
    return files


def _check_none(opts):
    return None


def _build_fixed(name, opts, threshold, hold=False):
    from .model import FixedTracker
    return ModelAdapter(name, FixedTracker(psr_threshold=threshold), psr_scale=1 / 65536,
                        scale=opts.scale_of(name), hold=hold)


def _build_float(name, opts):
    from sw_ps.float_tracker import FloatTracker
    return ModelAdapter(name, FloatTracker(psr_threshold=opts.psr_threshold), psr_scale=1.0,
                        scale=opts.scale_of(name))


def _build_rtl(name, opts):
    cls = _rtl_class()
    # Expected interface: FixedTracker's (init(frame, box), update(frame) ->
    # (ok, box), .last.psr in Q16.16, .last.updated, .last.cycles) and close().
    ad = ModelAdapter(name, cls(psr_threshold=opts.psr_threshold), psr_scale=1 / 65536,
                      scale=opts.scale_of(name))
    # A failed frame (a timeout, the simulator gone) leaves the co-simulation
    # out of step: waiting up to the timeout on every later frame is no use.
    ad.fatal_errors = True
    return ad


def _build_nanotrack(name, opts):
    files = _nanotrack_files(opts)

    def create():
        p = cv2.TrackerNano_Params()
        p.backbone = str(files["backbone"])
        p.neckhead = str(files["neckhead"])
        return cv2.TrackerNano_create(p)
    return OpenCvAdapter(name, create, scale=opts.scale_of(name))


def _opencv(create, fixed_size=False):
    def build(name, opts):
        return OpenCvAdapter(name, create, scale=opts.scale_of(name), fixed_size=fixed_size)
    return build


@dataclass(frozen=True)
class TrackerSpec:
    """A registered tracker.

    Parameters
    ----------
    name : str
        The CLI and results.json name.
    family : str
    description : str
    build : callable
        ``build(name, options) -> TrackerAdapter``; raises
        :class:`TrackerUnavailable` when it cannot be built here.
    check : callable
        ``check(options)``: cheap availability test (raises
        :class:`TrackerUnavailable`), run once before the evaluation.
    hardware : bool
        Runs in the PL (reports :data:`HW_FPS`).
    default : bool
        Part of the default ``--trackers`` set.
    """
    name: str
    family: str
    description: str
    build: object
    check: object = _check_none
    hardware: bool = False
    default: bool = True


TRACKERS = {s.name: s for s in (
    TrackerSpec("mosse4k-hw", "ours", "bit-exact model of the PL tracker (sim.model."
                "FixedTracker), PSR update gate on",
                lambda n, o: _build_fixed(n, o, o.psr_threshold), hardware=True),
    TrackerSpec("mosse4k-hw-nogate", "ours", "bit-exact model, gate off (threshold 0)",
                lambda n, o: _build_fixed(n, o, 0.0), hardware=True),
    TrackerSpec("mosse4k-float", "ours", "float64 reference (sw_ps.float_tracker."
                "FloatTracker), same gate", _build_float),
    TrackerSpec("mosse4k-rtl", "ours", "the emitted Verilog of the whole design under "
                "Verilator through the system test bench (sim.cosim.rtl_run.RtlTracker), same "
                "gate; only on the RTL check sequences", _build_rtl,
                check=lambda o: _rtl_class(), hardware=True),
    TrackerSpec("opencv-mosse", "correlation filter", "OpenCV legacy MOSSE",
                _opencv(lambda: cv2.legacy.TrackerMOSSE_create(), fixed_size=True)),
    TrackerSpec("opencv-kcf", "correlation filter", "OpenCV KCF (default parameters)",
                _opencv(lambda: cv2.TrackerKCF_create())),
    TrackerSpec("opencv-csrt", "correlation filter", "OpenCV CSRT (DCF with channel and "
                "spatial reliability)", _opencv(lambda: cv2.TrackerCSRT_create())),
    TrackerSpec("opencv-mil", "other", "OpenCV MIL (online boosting, multiple instance "
                "learning)", _opencv(lambda: cv2.TrackerMIL_create())),
    TrackerSpec("nanotrack", "siamese", "NanoTrack v2 (OpenCV TrackerNano, ONNX)",
                _build_nanotrack, check=_nanotrack_files),
)}

#: Per-axis downscale each tracker runs at by default (absent = 1). Empty:
#: every tracker sees the native resolution. Measured here (2 cores, one
#: OpenCV thread per job; ``python -m sim.eval --synthetic reef_haze
#: kelp_occlusion school_distractors shaky_cam --frames 60 --trackers
#: opencv-mosse opencv-kcf opencv-csrt opencv-mil nanotrack [--scale
#: NAME=0.5 ...]``): at 4K the slowest peers run at 2.4 fps (MIL) and 7.5
#: fps (CSRT), so the whole suite still takes minutes; at 1/2 per axis MIL
#: gains speed (8 fps) but its AUC falls from 0.73 to 0.41, KCF's from 0.81
#: to 0.54, OpenCV MOSSE's from 0.63 to 0.12, CSRT gets no faster and
#: NanoTrack does not change: the ~45x26 px targets become too small for
#: their features. Downscaling would penalise them for our choice rather
#: than for their algorithm. ``--scale NAME=F`` is there for bigger suites.
DEFAULT_SCALES = {}


def build_tracker(name, opts=None):
    """A fresh :class:`TrackerAdapter` for a registered name (or a sweep
    variant ``mosse4k-hw@psr=T``).

    Raises
    ------
    KeyError
        Unknown name.
    TrackerUnavailable
        The tracker cannot be built here.
    """
    opts = opts or EvalOptions()
    if name.startswith(SWEEP_PREFIX):
        t, hold = _parse_sweep_name(name)
        return _build_fixed(name, opts, t, hold)
    if name not in TRACKERS:
        raise KeyError(f"unknown tracker {name!r}; known: {', '.join(TRACKERS)}")
    return TRACKERS[name].build(name, opts)


def check_tracker(name, opts):
    """None if ``name`` can run here, else the reason (a string)."""
    if name.startswith(SWEEP_PREFIX):
        return None
    try:
        TRACKERS[name].check(opts)
    except TrackerUnavailable as e:
        return str(e)
    return None


def sweep_name(threshold, hold=False):
    return f"{SWEEP_PREFIX}{threshold:g}{HOLD_SUFFIX if hold else ''}"


def _parse_sweep_name(name):
    rest = name[len(SWEEP_PREFIX):]
    hold = rest.endswith(HOLD_SUFFIX)
    return float(rest[:-len(HOLD_SUFFIX)] if hold else rest), hold


# ----------------------------------------------------------------------------
# sequences
# ----------------------------------------------------------------------------

class _SceneSequence:
    """A :class:`sim.scenes.Scene` with the sequence interface of OtbSequence
    (its first ``max_frames`` frames when given: the same frames as the
    whole sequence's, unlike a config with fewer frames)."""

    def __init__(self, config, max_frames=None):
        self.scene = Scene(config)
        self.name = config.name
        self.size = (config.width, config.height)
        self.attributes = tuple(config.attributes)
        self.n = len(self.scene) if not max_frames else min(len(self.scene), max_frames)

    def __len__(self):
        return self.n

    def frame(self, k):
        if not 0 <= k < self.n:
            raise IndexError(f"frame index {k} is out of range for {self.n} frames")
        return self.scene.frame(k)

    def box(self, k):
        return self.scene.box(k)

    def boxes(self):
        return self.scene.boxes()[:self.n]

    def occlusion_fractions(self):
        """Hidden fraction of the target per frame (for the PSR analysis)."""
        return [round(self.scene.occlusion(k), 4) for k in range(len(self))]


def _canonical_attributes(attrs):
    out = []
    for a in attrs:
        c = OTB_ATTRIBUTE_ALIASES.get(a.lower(), a.lower() if a.lower() in ATTRIBUTES else a)
        if c not in out:
            out.append(c)
    return tuple(out)


@dataclass(frozen=True)
class SourceSpec:
    """Where a sequence comes from (picklable; opened in the worker).

    Parameters
    ----------
    name : str
        The sequence name in results.json.
    kind : {"synthetic", "otb", "otb-uw"}
    config : SceneConfig or None
        For ``synthetic``.
    path : str or None
        The OTB folder for ``otb`` and ``otb-uw``.
    max_frames : int or None
        Only the first N frames (an RTL check sequence; a synthetic one is
        cut from the whole sequence, so its frames are the same).
    uw_strength, uw_water, uw_seed
        The underwater-ize transform of ``otb-uw`` (seed None: from the name).
    """
    name: str
    kind: str
    config: SceneConfig = None
    path: str = None
    max_frames: int = None
    uw_strength: float = 1.0
    uw_water: str = "green"
    uw_seed: int = None

    @property
    def group(self):
        return {"synthetic": "synthetic", "otb": "real", "otb-uw": "real-uw"}[self.kind]

    def describe(self):
        if self.kind == "synthetic":
            c = self.config
            d = dict(kind=self.kind, scene=c.as_dict())
            if self.max_frames:
                d["max_frames"] = self.max_frames
            return d
        d = dict(kind=self.kind, path=str(self.path), max_frames=self.max_frames)
        if self.kind == "otb-uw":
            d.update(underwater=dict(strength=self.uw_strength, water=self.uw_water,
                                     seed=self.seed(), attributes=list(UW_ATTRIBUTES)))
        return d

    def expected_frames(self):
        """Frame count for the progress bar (a guess for unreadable folders)."""
        if self.kind == "synthetic":
            n = self.config.frames
            return min(n, self.max_frames) if self.max_frames else n
        img = pathlib.Path(self.path) / "img"
        try:
            n = sum(1 for p in img.iterdir() if p.suffix.lower() in (".jpg", ".jpeg", ".png"))
        except OSError:
            return 0
        return min(n, self.max_frames) if self.max_frames else n

    def open(self):
        """The sequence object (``name``, ``size``, ``attributes``, ``len``,
        ``frame(k)`` RGB uint8, ``box(k)``, ``boxes()``).

        Raises
        ------
        SequenceError
            A missing or malformed OTB folder; the message names it.
        """
        if self.kind == "synthetic":
            seq = _SceneSequence(self.config, self.max_frames)
            seq.name = self.name
            return seq
        base = pathlib.Path(self.path).name
        try:
            seq = OtbSequence(self.path, max_frames=self.max_frames)
        except SequenceError as e:
            # Name the sequence as results.json does (Car4-uw, Car4#2).
            raise SequenceError(str(e).replace(f"sequence {base}:", f"sequence {self.name}:",
                                               1)) from None
        seq.name = self.name        # frame errors name it too
        seq.attributes = _canonical_attributes(seq.attributes)
        if self.kind == "otb-uw":
            seq = UnderwaterSequence(seq, seed=self.seed(), strength=self.uw_strength,
                                     water=self.uw_water)
        seq.name = self.name
        return seq

    def seed(self):
        """Seed of the underwater-ize transform: ``uw_seed`` or the CRC-32 of
        the folder name (each sequence its own snow, the same every run)."""
        if self.uw_seed is not None:
            return self.uw_seed
        return zlib.crc32(pathlib.Path(self.path).name.encode()) & 0x7FFFFFFF


_RTL_ITEM = None


def parse_rtl_item(text, default_frames=DEFAULT_RTL_FRAMES):
    """``"Car4[:40]"`` or ``"Car4:40"`` -> ``("Car4", 40)``; ``"Car4"`` ->
    ``("Car4", default_frames)``.

    Raises
    ------
    ValueError
        An empty name or fewer than 2 frames.
    """
    import re
    global _RTL_ITEM
    _RTL_ITEM = _RTL_ITEM or re.compile(r"^(?P<name>.+?)(?:\[:(?P<a>\d+)\]|:(?P<b>\d+))?$")
    m = _RTL_ITEM.match(text.strip())
    if not m or not m.group("name").strip():
        raise ValueError(f"--rtl-sequences {text!r}: expected NAME or NAME[:N]")
    n = int(m.group("a") or m.group("b") or default_frames)
    if n < 2:
        raise ValueError(f"--rtl-sequences {text!r}: need at least 2 frames (one to "
                         f"initialise, one to track)")
    return m.group("name").strip(), n


def _spec_from_meta(name, meta):
    """The SourceSpec of an evaluated sequence of a saved results.json."""
    src = meta.get("source") or {}
    kind = src.get("kind")
    if kind == "synthetic":
        cfg = SceneConfig(**src["scene"])
        return SourceSpec(name, "synthetic", config=cfg, max_frames=src.get("max_frames"))
    if kind == "otb":
        return SourceSpec(name, "otb", path=src["path"], max_frames=src.get("max_frames"))
    if kind == "otb-uw":
        uw = src.get("underwater") or {}
        return SourceSpec(name, "otb-uw", path=src["path"], max_frames=src.get("max_frames"),
                          uw_strength=uw.get("strength", 1.0), uw_water=uw.get("water", "green"),
                          uw_seed=uw.get("seed"))
    return None


def resolve_rtl_sequences(items, specs=(), otb_paths=(), default_frames=DEFAULT_RTL_FRAMES,
                          width=None, height=None, seed_offset=0):
    """The RTL check sequences: ``(specs, errors)``.

    Each item (``NAME[:N]``) names a sequence of the run (``specs``: the
    same source, cut to its first N frames), else an OTB folder among
    ``otb_paths`` (``NAME-uw``: its underwater-ized copy), else a synthetic
    suite sequence (at ``width`` x ``height``). ``errors`` are ``(item,
    reason)`` pairs of the items that name none of these.
    """
    by_name = {s.name: s for s in specs}
    otb = {pathlib.Path(p).name: pathlib.Path(p) for p in otb_paths}
    out, errors, seen = [], [], set()
    for item in items:
        base, n = parse_rtl_item(item, default_frames)
        name = f"{base}[:{n}]"
        if name in seen:
            continue
        seen.add(name)
        spec = by_name.get(base)
        if spec is None and base in otb:
            spec = SourceSpec(base, "otb", path=str(otb[base]))
        elif spec is None and base.endswith("-uw") and base[:-3] in otb:
            spec = SourceSpec(base, "otb-uw", path=str(otb[base[:-3]]))
        elif spec is None and base in synthetic_names():
            cfg = synthetic_config(base, None, width, height, seed_offset)
            spec = SourceSpec(base, "synthetic", config=cfg)
        if spec is None:
            errors.append((name, f"RTL check: no sequence {base!r} (not among the run's "
                                 f"sequences, --sequences or the synthetic suite)"))
            continue
        cap = min(n, spec.max_frames) if spec.max_frames else n
        out.append(dataclasses.replace(spec, name=name, max_frames=cap))
    return out, errors


def synthetic_names():
    """Names ``--synthetic`` accepts: the suite, then the easy suite."""
    return list(SUITE) + [c.name for c in easy_suite()]


def synthetic_config(name, frames=None, width=None, height=None, seed_offset=0):
    """The config of a suite (or easy-suite) sequence with overrides.

    Raises
    ------
    ValueError
        Unknown name or an invalid override (the message names it).
    """
    easy = {c.name: c for c in easy_suite()}
    if name in SUITE:
        cfg = SUITE[name]
    elif name in easy:
        cfg = easy[name]
    else:
        raise ValueError(f"unknown synthetic sequence {name!r}; known: "
                         f"{', '.join(synthetic_names())}")
    over = {k: v for k, v in (("frames", frames), ("width", width), ("height", height))
            if v is not None}
    if seed_offset:
        over["seed"] = cfg.seed + seed_offset
    return dataclasses.replace(cfg, **over)


# ----------------------------------------------------------------------------
# running one sequence
# ----------------------------------------------------------------------------

class _Views:
    """The frame in each form some tracker wants, made once per frame."""

    def __init__(self, rgb):
        self.rgb = rgb
        self._cache = {}

    def get(self, adapter):
        key = adapter.input_key
        if key not in self._cache:
            self._cache[key] = adapter.prepare(self.rgb)
        return self._cache[key]


_MAX_UPDATE_ERRORS = 3


class _Run:
    """One tracker on one sequence: boxes, failures, time."""

    def __init__(self, name, adapter=None, error=None):
        self.name = name
        self.adapter = adapter
        self.dead = adapter is None
        self.boxes = []
        self.failures = 0
        self.seconds = 0.0
        self.init_seconds = 0.0
        self.errors = [error] if error else []
        self.update_errors = 0
        self.resolution = None
        self.scale = adapter.scale if adapter is not None else 1.0

    def start(self, views, box):
        self.boxes.append(tuple(float(v) for v in box))
        if self.dead:
            return
        ad = self.adapter
        img = views.get(ad)
        nbox = ad.begin(views.rgb.shape, img.shape, box)
        self.resolution = f"{img.shape[1]}x{img.shape[0]}"
        t0 = time.perf_counter()
        try:
            ad.init_native(img, nbox)
        except Exception as e:
            self.dead = True
            self.errors.append(f"{self.name}: init failed: {type(e).__name__}: {e}")
        self.init_seconds = time.perf_counter() - t0
        self.seconds += self.init_seconds

    def step(self, views, k):
        last = self.boxes[-1]
        if self.dead:
            self.boxes.append(last)
            self.failures += 1
            return
        ad = self.adapter
        img = views.get(ad)
        t0 = time.perf_counter()
        try:
            ok, nb = ad.update_native(img)
        except Exception as e:
            ok, nb = False, None
            self.update_errors += 1
            if self.update_errors <= _MAX_UPDATE_ERRORS:
                self.errors.append(f"{self.name}: update failed on frame {k + 1}: "
                                   f"{type(e).__name__}: {e}")
            if ad.fatal_errors:
                self.dead = True
                self.errors.append(f"{self.name}: stopped after the failure on frame {k + 1} "
                                   f"(later frames keep the last box)")
        self.seconds += time.perf_counter() - t0
        box = None
        if ok:
            box = ad.to_frame(nb)
            if not (all(math.isfinite(v) for v in box) and box[2] > 0 and box[3] > 0):
                box = None
        if box is None:
            self.boxes.append(last)
            self.failures += 1
        else:
            self.boxes.append(box)

    def close(self):
        """Close the tracker (the RTL's co-simulation process); errors are
        recorded, not raised."""
        if self.adapter is None:
            return
        try:
            self.adapter.close()
        except Exception as e:
            self.errors.append(f"{self.name}: close failed: {type(e).__name__}: {e}")

    def result(self):
        d = dict(boxes=[list(b) for b in self.boxes], failures=self.failures,
                 seconds=self.seconds, init_seconds=self.init_seconds,
                 resolution=self.resolution, scale=self.scale, errors=self.errors)
        if self.update_errors > _MAX_UPDATE_ERRORS:
            d["errors"] = self.errors + [f"{self.name}: {self.update_errors} update errors in "
                                         f"all"]
        if self.adapter is not None:
            d.update(self.adapter.extras())
        return d


def evaluate_sequence(spec, tracker_names, opts=None, progress=None, raw=False):
    """Run every tracker over one sequence in lockstep; every tracker is
    closed at the end, also when the sequence or a tracker fails.

    Parameters
    ----------
    spec : SourceSpec
    tracker_names : list of str
    opts : EvalOptions
    progress : callable or None
        Called with a frame count as frames complete.
    raw : bool
        Our trackers also report ``steps`` (raw PSR, update flag, cycles per
        tracked frame; the RTL check).

    Returns
    -------
    dict
        ``name``, ``group``, ``source``, ``errors`` (list of str) and, when
        the sequence could be read to the end, ``frames``, ``size``,
        ``attributes``, ``ground_truth`` and ``trackers`` (per tracker:
        ``boxes``, ``failures``, ``seconds``, ``resolution``, ...). A
        sequence that fails to load or to read mid-way has no ``trackers``.
    """
    opts = opts or EvalOptions()
    progress = progress or (lambda n: None)
    out = dict(name=spec.name, group=spec.group, source=spec.describe(), errors=[])
    expected = spec.expected_frames()
    t_wall = time.perf_counter()
    try:
        seq = spec.open()
        n = len(seq)
        gt = np.asarray(seq.boxes(), dtype=np.float64)
        out.update(frames=n, size=list(seq.size), attributes=list(seq.attributes))
        if hasattr(seq, "occlusion_fractions"):
            out["occlusion"] = seq.occlusion_fractions()
        frame = seq.frame(0)
    except SequenceError as e:
        out["errors"].append(str(e))
        progress(expected)
        return out
    runs = {}
    try:
        for name in tracker_names:
            try:
                runs[name] = _Run(name, build_tracker(name, opts))
            except Exception as e:
                runs[name] = _Run(name, error=f"{name}: {type(e).__name__}: {e}")
            if raw and isinstance(runs[name].adapter, ModelAdapter):
                runs[name].adapter.raw = True
        views = _Views(frame)
        for run in runs.values():
            run.start(views, seq.box(0))
        progress(1)
        for k in range(1, n):
            try:
                frame = seq.frame(k)
            except SequenceError as e:
                out["errors"].append(f"{e} (frame {k + 1} of {n}; the sequence is not scored)")
                progress(max(0, expected - k))
                return out
            views = _Views(frame)
            for run in runs.values():
                run.step(views, k)
            progress(1)
    finally:
        for run in runs.values():
            run.close()
    if expected > n:
        progress(expected - n)
    out["ground_truth"] = gt.tolist()
    out["trackers"] = {name: run.result() for name, run in runs.items()}
    out["wall_s"] = time.perf_counter() - t_wall
    return out


# -- worker processes --------------------------------------------------------

_QUEUE = None


def _worker_init(q, cv_threads):
    global _QUEUE
    _QUEUE = q
    if cv_threads:
        cv2.setNumThreads(int(cv_threads))


def _worker(spec, names, opts, raw=False):
    def progress(n):
        if n:
            _QUEUE.put(n)
    try:
        return evaluate_sequence(spec, names, opts, progress, raw)
    except Exception as e:      # a bug must not take the other sequences down
        return dict(name=spec.name, group=spec.group, source=spec.describe(),
                    errors=[f"sequence {spec.name}: internal error {type(e).__name__}: {e}\n"
                            f"{traceback.format_exc()}"])


def _run_all(specs, names, opts, jobs, progress, rtl=()):
    """Every spec with ``names``, and every ``rtl`` spec (the RTL check) with
    the RTL and its reference; returns the outputs, ``specs`` then ``rtl``."""
    from tqdm import tqdm
    tasks = [(s, list(names), False) for s in specs] + \
        [(s, [RTL_REFERENCE, RTL_NAME], True) for s in rtl]
    total = sum(t[0].expected_frames() for t in tasks)
    bar = tqdm(total=total, unit="frame", desc="eval", disable=not progress, smoothing=0.05)
    # Expensive sequences first, so the last job to finish is a short one.
    order = sorted(range(len(tasks)), key=lambda i: -_cost(tasks[i][0], tasks[i][2]))
    out = [None] * len(tasks)
    try:
        if jobs <= 1 or len(tasks) <= 1:
            for i in order:
                bar.set_postfix_str(tasks[i][0].name)
                out[i] = evaluate_sequence(*tasks[i][:2], opts, bar.update, tasks[i][2])
        else:
            # spawn, not fork: OpenCV's thread pool does not survive a fork.
            ctx = mp.get_context("spawn")
            q = ctx.Queue()
            with ctx.Pool(min(jobs, len(tasks)), initializer=_worker_init,
                          initargs=(q, opts.cv_threads)) as pool:
                pending = {i: pool.apply_async(_worker, (tasks[i][0], tasks[i][1], opts,
                                                         tasks[i][2])) for i in order}
                while pending:
                    try:
                        bar.update(q.get(timeout=0.2))
                    except queue_mod.Empty:
                        pass
                    for i in [i for i, r in pending.items() if r.ready()]:
                        out[i] = pending.pop(i).get()
                        bar.set_postfix_str(tasks[i][0].name)
                while True:
                    try:
                        bar.update(q.get_nowait())
                    except queue_mod.Empty:
                        break
    finally:
        bar.close()
    return out


def _cost(spec, rtl=False):
    if rtl:     # a co-simulation: longer than any sequence of the models
        w, h = (spec.config.width, spec.config.height) if spec.kind == "synthetic" else (1, 1)
        return 1e9 + spec.expected_frames() * w * h
    if spec.kind == "synthetic":
        n = spec.expected_frames()
        return n * spec.config.width * spec.config.height / 1e5 + n
    return spec.expected_frames()


# ----------------------------------------------------------------------------
# scoring and aggregation
# ----------------------------------------------------------------------------

def _mean_of(entries):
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


def _score(run, gt):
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


def _resolution_summary(seqs, meta):
    """``{group: "WxH, ..."}`` of what a tracker saw, with the scale."""
    out = {}
    for g in GROUPS:
        res = sorted({(s["resolution"], s["scale"]) for name, s in seqs.items()
                      if meta[name]["group"] == g and s["resolution"]})
        if res:
            out[g] = ", ".join(r if sc == 1 else f"{r} (1/{1 / sc:g})" for r, sc in res)
    return out


def aggregate(outputs, tracker_names, unavailable, sweep=(), opts=None, extra=None,
              rtl_outputs=(), rtl_requested=()):
    """results.json from the per-sequence outputs of :func:`evaluate_sequence`
    (``rtl_outputs``: those of the RTL check sequences ``rtl_requested``)."""
    opts = opts or EvalOptions()
    meta = {}
    errors = []
    for o in outputs:
        evaluated = "trackers" in o
        meta[o["name"]] = dict(group=o["group"], source=o["source"], frames=o.get("frames"),
                               size=o.get("size"), attributes=o.get("attributes", []),
                               errors=o["errors"], evaluated=evaluated,
                               wall_s=o.get("wall_s"))
        if evaluated:
            meta[o["name"]]["ground_truth"] = o["ground_truth"]
        if "occlusion" in o:
            meta[o["name"]]["occlusion"] = o["occlusion"]
        errors.extend(o["errors"])
    done = [o for o in outputs if "trackers" in o]

    def entry(name, keep_boxes=True):
        seqs = {}
        for o in done:
            s = _score(o["trackers"][name], o["ground_truth"])
            for err in s["errors"]:
                errors.append(f"sequence {o['name']}: {err}")
            if not keep_boxes:
                for key in ("boxes", "center_error_px", "psr"):
                    s.pop(key, None)
            seqs[o["name"]] = s
        e = dict(mean=_mean_of(seqs.values()),
                 groups={g: _mean_of(v for k, v in seqs.items() if meta[k]["group"] == g)
                         for g in GROUPS if any(meta[k]["group"] == g for k in seqs)},
                 attributes={a: _mean_of(v for k, v in seqs.items()
                                         if a in meta[k]["attributes"])
                             for a in PLOT_ATTRIBUTES
                             if any(a in meta[k]["attributes"] for k in seqs)},
                 resolution=_resolution_summary(seqs, meta), sequences=seqs)
        e["gated_frames"] = sum(s.get("gated_frames", 0) for s in seqs.values())
        return e

    trackers = {}
    for name in tracker_names:
        spec = TRACKERS[name]
        if name == RTL_NAME:
            continue        # scored on the RTL check sequences only, below
        if name in unavailable:
            e = dict(available=False, error=unavailable[name],
                     mean=dict(precision_20=None, auc=None, fps=None), sequences={})
            errors.append(unavailable[name])
        else:
            e = dict(available=True, **entry(name))
        e.update(family=spec.family, description=spec.description)
        if spec.hardware:
            e[HW_FPS_KEY] = HW_FPS
        if name in ("mosse4k-hw", "mosse4k-float", "mosse4k-rtl"):
            e["psr_threshold"] = opts.psr_threshold
        elif name == "mosse4k-hw-nogate":
            e["psr_threshold"] = 0.0
        trackers[name] = e

    psr_sweep = None
    if sweep:
        # Rows: the sweep runs plus the registered gate-off and gated trackers.
        sources = {sweep_name(t, h): (t, h) for t, h in sweep}
        for name, t in (("mosse4k-hw-nogate", 0.0), ("mosse4k-hw", opts.psr_threshold)):
            if name in trackers and trackers[name].get("available"):
                sources.setdefault(name, (t, False))
        rows = {}
        for name, (t, hold) in sorted(sources.items(), key=lambda x: (x[1][1], x[1][0])):
            e = trackers[name] if name in trackers else entry(name, keep_boxes=False)
            frames = sum(s["frames"] - 1 for s in e["sequences"].values())
            rows[sweep_name(t, hold)[len(SWEEP_PREFIX):]] = dict(
                threshold=t, hold=hold, run=name, mean=e["mean"], groups=e["groups"],
                attributes=e["attributes"],
                gated_share=(e["gated_frames"] / frames if frames else None),
                sequences={k: dict(precision_20=v["precision_20"], auc=v["auc"],
                                   gated_frames=v.get("gated_frames"))
                           for k, v in e["sequences"].items()})
        psr_sweep = dict(chosen=opts.psr_threshold, by_threshold=rows)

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
        _put_rtl(res, entry, check)
    return res


# -- the RTL check -------------------------------------------------------------

def _seq_base(name):
    """``Car4[:40]`` -> ``Car4``."""
    return name.split("[:")[0]


def _frame_clocks(size):
    """Clocks per frame of the raster the test bench streams at ``size``
    (4 pixels a clock with blanking; ``sim.cosim.rtl_run``'s timing), or None."""
    try:
        from .cosim.rtl_run import _timing
        h_total, v_total = _timing(int(size[0]), int(size[1]))
    except Exception:
        return None
    return h_total * v_total // 4


def _min_frame_clocks():
    """The bench's least clocks a frame below 1080p (``sim.cosim.rtl_run``)."""
    try:
        from .cosim.rtl_run import MIN_FRAME_CLOCKS
        return int(MIN_FRAME_CLOCKS)
    except Exception:
        return 300_000


def _box_diff(a, b):
    return max(abs(float(x) - float(y)) for x, y in zip(a, b))


def _compare_rtl(o, main_trackers=None):
    """One RTL check sequence: ``mosse4k-rtl`` against ``mosse4k-hw`` frame
    by frame. Returns ``(check_entry, rtl_score or None)``."""
    d = dict(source=o["source"], frames=o.get("frames"), size=o.get("size"),
             attributes=o.get("attributes", []), errors=list(o["errors"]),
             wall_s=o.get("wall_s"), evaluated="trackers" in o, compared_frames=0,
             rtl_failed_frames=None, rtl_model_position_mismatches=None,
             rtl_model_psr_mismatches=None, rtl_model_update_mismatches=None,
             first_mismatch_frame=None, max_position_diff_px=None, cycles_per_frame=[],
             cycles=None, frame_clocks=(_frame_clocks(o["size"]) if o.get("size") else None),
             model_equals_main_run=None, agree=False)
    if "trackers" not in o:
        return d, None
    gt = o["ground_truth"]
    n = len(gt)
    rt, mt = o["trackers"][RTL_NAME], o["trackers"][RTL_REFERENCE]
    for t in (rt, mt):
        d["errors"] += t["errors"]
    s_rtl, s_ref = _score(rt, gt), _score(mt, gt)
    s_rtl["init_seconds"] = rt.get("init_seconds")
    s_rtl["sim_fps"] = ((n - 1) / (rt["seconds"] - rt.get("init_seconds", 0.0))
                        if rt["seconds"] - rt.get("init_seconds", 0.0) > 0 and n > 1 else None)
    r_steps = rt.get("steps") or []
    m_steps = mt.get("steps") or []
    r_steps = r_steps + [None] * (n - 1 - len(r_steps))
    m_steps = m_steps + [None] * (n - 1 - len(m_steps))
    pos = psr = upd = 0
    failed = 0
    first = None
    diffs = []
    for k in range(1, n):
        r, m = r_steps[k - 1], m_steps[k - 1]
        if r is None or m is None:
            failed += r is None
            continue
        d["compared_frames"] += 1
        diff = _box_diff(rt["boxes"][k], mt["boxes"][k])
        diffs.append(diff)
        bad = False
        if diff > 1e-6:
            pos += 1
            bad = True
        if r["psr"] != m["psr"]:
            psr += 1
            bad = True
        if r["updated"] != m["updated"]:
            upd += 1
            bad = True
        if bad and first is None:
            first = k + 1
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
        entry = dict(available=True, check_only=True, mean=_mean_of(seqs.values()), groups={},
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


def _put_rtl(results, entry, check):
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


def _loadavg():
    """1-minute load average (None where the OS has none): FPS figures of a
    run on a busy machine are low, and the page says so."""
    try:
        return round(os.getloadavg()[0], 2)
    except (AttributeError, OSError):
        return None


def run_evaluation(specs, tracker_names, opts=None, jobs=1, sweep=(), progress=True,
                   rtl_specs=(), rtl_errors=()):
    """Evaluate ``tracker_names`` on ``specs``; returns the results dict.

    Trackers that cannot run here (:class:`TrackerUnavailable`) are recorded
    with their error and the others run. ``sweep`` (pairs ``(threshold,
    hold)``) adds ``mosse4k-hw@psr=T[+hold]`` runs, reported under
    ``psr_sweep`` together with ``mosse4k-hw`` and ``mosse4k-hw-nogate``.
    ``mosse4k-rtl`` runs on ``rtl_specs`` only (the RTL check), together
    with ``mosse4k-hw``; ``rtl_errors`` are RTL check sequences that could
    not be resolved (recorded).
    """
    opts = opts or EvalOptions()
    unavailable = {}
    for name in tracker_names:
        why = check_tracker(name, opts)
        if why:
            unavailable[name] = why
    run_names = [n for n in tracker_names if n not in unavailable and n != RTL_NAME]
    rtl_run = list(rtl_specs) if RTL_NAME in tracker_names and RTL_NAME not in unavailable \
        else []
    sweep = sorted(set((float(t), bool(h)) for t, h in sweep))
    run_names += [sweep_name(t, h) for t, h in sweep]
    load0 = _loadavg()
    t0 = time.perf_counter()
    if run_names:
        outputs = _run_all(specs, run_names, opts, jobs, progress, rtl_run)
    else:
        outputs = [evaluate_sequence(s, [], opts) for s in specs] + (
            _run_all([], [], opts, jobs, progress, rtl_run) if rtl_run else [])
    outputs, rtl_outputs = outputs[:len(specs)], outputs[len(specs):]
    rtl_outputs += [_unresolved(e) for e in rtl_errors]
    wall = time.perf_counter() - t0
    extra = dict(run=dict(
        date=datetime.datetime.now().astimezone().isoformat(timespec="seconds"),
        wall_s=wall, jobs=jobs, cv_threads=opts.cv_threads, cpu_count=os.cpu_count(),
        loadavg=dict(start=load0, end=_loadavg()),
        python=platform.python_version(), numpy=np.__version__, opencv=cv2.__version__,
        machine=platform.machine(), psr_threshold=opts.psr_threshold,
        rtl_status=check_tracker("mosse4k-rtl", opts) or "available",
        nanotrack_dir=opts.nanotrack_dir, scales=dict(opts.scales)))
    return aggregate(outputs, tracker_names, unavailable, sweep, opts, extra, rtl_outputs,
                     [s.name for s in rtl_specs] + [e[0] for e in rtl_errors])


def _unresolved(item):
    """The output of an RTL check sequence that names no known sequence."""
    name, why = item
    return dict(name=name, group="rtl", source=dict(kind="unknown", request=name),
                errors=[f"sequence {name}: {why}"])


def run_rtl_check(rtl_specs, opts=None, jobs=1, progress=True, rtl_errors=(),
                  main_trackers=None):
    """Only the RTL check: ``(entry, check)`` as :func:`rtl_results` gives
    them, plus the wall time under ``check["wall_s"]``."""
    opts = opts or EvalOptions()
    why = check_tracker(RTL_NAME, opts)
    load0 = _loadavg()
    t0 = time.perf_counter()
    outputs = [] if why else _run_all([], [], opts, jobs, progress, list(rtl_specs))
    outputs += [_unresolved(e) for e in rtl_errors]
    entry, check = rtl_results(outputs, why, [s.name for s in rtl_specs] +
                               [e[0] for e in rtl_errors], opts, main_trackers)
    check.update(wall_s=time.perf_counter() - t0, jobs=jobs,
                 loadavg=dict(start=load0, end=_loadavg()))
    return entry, check


def merge_rtl_check(results, entry, check, argv=None):
    """``results`` (a loaded results.json) with the RTL check replaced by
    ``entry`` / ``check`` (from :func:`run_rtl_check`); modified in place and
    returned."""
    _put_rtl(results, entry, check)
    check["merged"] = dict(
        date=datetime.datetime.now().astimezone().isoformat(timespec="seconds"),
        argv=list(argv) if argv is not None else None)
    return results


# ----------------------------------------------------------------------------
# plots
# ----------------------------------------------------------------------------

_STYLE = {"mosse4k-hw": ("#d62728", "-", 2.4), "mosse4k-hw-nogate": ("#ff7f0e", "-", 1.6),
          "mosse4k-float": ("#8c564b", ":", 2.0), "mosse4k-rtl": ("#e377c2", "-", 1.6),
          "opencv-mosse": ("#1f77b4", "--", 1.5), "opencv-kcf": ("#17becf", "--", 1.5),
          "opencv-csrt": ("#2ca02c", "--", 1.5), "opencv-mil": ("#7f7f7f", "--", 1.5),
          "nanotrack": ("#9467bd", "-.", 1.8)}


def _available(results):
    """Trackers run on the evaluation's sequences (not ``mosse4k-rtl``, which
    is scored on the RTL check sequences only)."""
    return [n for n, t in results["trackers"].items()
            if t.get("available") and not t.get("check_only")]


def _curves(results, name, seq_names):
    seqs = results["trackers"][name]["sequences"]
    pcs = [seqs[s]["precision_curve"] for s in seq_names if s in seqs]
    scs = [seqs[s]["success_curve"] for s in seq_names if s in seqs]
    if not pcs:
        return None, None
    return np.mean(pcs, axis=0), np.mean(scs, axis=0)


def plot_curves(results, seq_names, title, path):
    """Mean precision and success curves of every tracker over ``seq_names``."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, (ap, asu) = plt.subplots(1, 2, figsize=(12, 4.6))
    rows = []
    for name in _available(results):
        pc, sc = _curves(results, name, seq_names)
        if pc is not None:
            rows.append((name, pc, sc))
    for ax, idx, xs, key, xl in ((ap, 1, PRECISION_THRESHOLDS, lambda c: c[20],
                                  "location error threshold (px)"),
                                 (asu, 2, SUCCESS_THRESHOLDS, lambda c: c.mean(),
                                  "overlap threshold (IoU)")):
        for row in sorted(rows, key=lambda r: -key(r[idx])):
            name, c = row[0], row[idx]
            colour, ls, lw = _STYLE.get(name, (None, "-", 1.2))
            ax.plot(xs, c, color=colour, ls=ls, lw=lw, label=f"{name} [{key(c):.3f}]",
                    zorder=3 if name == "mosse4k-hw" else 2)
        ax.set_xlabel(xl)
        ax.set_ylim(0, 1.02)
        ax.set_xlim(xs[0], xs[-1])
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, loc="lower right" if idx == 1 else "lower left")
    ap.axvline(20, color="k", lw=0.6, ls=":")
    ap.set_ylabel("precision")
    asu.set_ylabel("success rate")
    ap.set_title(f"Precision plots of OPE: {title}", fontsize=10)
    asu.set_title(f"Success plots of OPE: {title}", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)


def plot_speed(results, path):
    """Mean AUC against FPS (log scale), with the hardware's rate."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(7, 4.4))
    for name in _available(results):
        m = results["trackers"][name]["mean"]
        if m.get("fps") and m.get("auc") is not None:
            colour = _STYLE.get(name, (None,))[0]
            ax.scatter(m["fps"], m["auc"], color=colour, s=40, zorder=3)
            # The gate variants sit on top of each other: label one below.
            off = (4, -16) if name == "mosse4k-hw-nogate" else (4, 4)
            ax.annotate(f"{name}\n({m['fps']:.0f} fps)", (m["fps"], m["auc"]), fontsize=7,
                        xytext=off, textcoords="offset points")
    hw = [n for n in ("mosse4k-hw", "mosse4k-rtl") if n in _available(results)]
    for name in hw[:1]:
        m = results["trackers"][name]["mean"]
        if m.get("auc") is not None:
            ax.scatter(HW_FPS, m["auc"], marker="*", s=160,
                       color=_STYLE.get(name, ("k",))[0], zorder=4)
            ax.annotate(f"{name} in the PL\n({HW_FPS:.0f} fps, 4K)", (HW_FPS, m["auc"]),
                        fontsize=7, xytext=(9, 4), textcoords="offset points")
    ax.set_xscale("log")
    ax.set_xlabel("frames per second (tracker time only; this machine's CPU, "
                  "star: hardware at 148.5 MHz)", fontsize=8)
    ax.set_ylabel("mean success AUC (all sequences)")
    ax.grid(alpha=0.3, which="both")
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)


def _evaluated(results, group=None, attribute=None):
    return [n for n, m in results["sequences"].items() if m["evaluated"]
            and (group is None or m["group"] == group)
            and (attribute is None or attribute in m["attributes"])]


def write_plots(results, out):
    """All plots into ``out``; returns the file names written, in order."""
    out = pathlib.Path(out)
    files = []
    if not _available(results) or not _evaluated(results):
        return files
    plot_curves(results, _evaluated(results), "all sequences", out / "overall.png")
    files.append("overall.png")
    for g, fname in (("synthetic", "synthetic.png"), ("real", "real.png")):
        seqs = _evaluated(results, g) + (_evaluated(results, "real-uw") if g == "real" else [])
        if seqs:
            title = GROUP_TITLES[g] + (" + underwater-ized" if g == "real" and
                                       _evaluated(results, "real-uw") else "")
            plot_curves(results, seqs, title, out / fname)
            files.append(fname)
    for a in PLOT_ATTRIBUTES:
        seqs = _evaluated(results, attribute=a)
        if seqs:
            plot_curves(results, seqs, f"{a.replace('_', ' ')} ({len(seqs)} sequences)",
                        out / f"attr_{a}.png")
            files.append(f"attr_{a}.png")
    plot_speed(results, out / "speed.png")
    files.append("speed.png")
    return files


# ----------------------------------------------------------------------------
# tables
# ----------------------------------------------------------------------------

def _f(v, nd=3):
    return "–" if v is None else f"{v:.{nd}f}"


def _fps(v):
    if v is None:
        return "–"
    return f"{v:.0f}" if v >= 10 else f"{v:.1f}"


def _sim_fps(v):
    """A simulation's frames per second (often well below 1)."""
    if v is None:
        return "–"
    return _fps(v) if v >= 10 else f"{v:#.2g}"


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
    return f"{_f(s['precision_20'])} / {_f(s['auc'])}" if s else "–"


def _bold_best(cells, values):
    best = max((v for v in values if v is not None), default=None)
    return [f"**{c}**" if v is not None and best is not None and v >= best - 1e-9 else c
            for c, v in zip(cells, values)]


def _res_text(t):
    r = t.get("resolution") or {}
    return "; ".join(f"{v} ({k})" for k, v in r.items()) or "–"


def summary_table(results):
    names = list(results["trackers"])
    groups = [g for g in GROUPS if _evaluated(results, g)]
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
                 _fps(t.get(HW_FPS_KEY)), _res_text(t)]
            lines.append("| " + " | ".join(row) + " |")
            continue
        m = t["mean"]
        row = [f"`{n}`", _cell(m)] + [_cell(t["groups"].get(g)) for g in groups] + \
            [str(m.get("failures", 0)), _fps(m["fps"]),
             _fps(t.get(HW_FPS_KEY)) if t.get(HW_FPS_KEY) else "–", _res_text(t)]
        lines.append("| " + " | ".join(row) + " |")
    return "\n".join(lines)


def sequence_table(results):
    names = _available(results)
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
    for label, key in (("**mean**", None),):
        cells = [_cell(results["trackers"][n]["mean"]) for n in names]
        aucs = [results["trackers"][n]["mean"]["auc"] for n in names]
        lines.append("| " + " | ".join([label, "", "", ""] + _bold_best(cells, aucs)) + " |")
    fps = [_fps(results["trackers"][n]["mean"]["fps"]) for n in names]
    lines.append("| FPS (CPU) | | | | " + " | ".join(fps) + " |")
    return "\n".join(lines)


def attribute_table(results):
    names = _available(results)
    head = ["attribute", "sequences"] + [f"`{n}`" for n in names]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for a in PLOT_ATTRIBUTES:
        seqs = _evaluated(results, attribute=a)
        if not seqs:
            continue
        ms = [results["trackers"][n]["attributes"].get(a) for n in names]
        cells = [_cell(m) for m in ms]
        lines.append("| " + " | ".join([a.replace("_", " "), str(len(seqs))]
                                       + _bold_best(cells, [m and m["auc"] for m in ms]))
                     + " |")
    return "\n".join(lines)


def _int(v):
    return "–" if v is None else f"{v:,}"


def _cycles_text(c):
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
            _f(per, 1), _f(r.get("init_seconds"), 0)]) + " |")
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
             f"{_min_frame_clocks():,} clocks a frame so that a frame's processing fits in "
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
    sw = results.get("psr_sweep")
    if not sw:
        return ""
    head = ["PSR threshold", "all P@20 / AUC", "synthetic P@20 / AUC", "real (+uw) AUC",
            "occlusion AUC", "distractors AUC", "frames gated"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]

    def real_auc(e):
        vals = [e["groups"][g]["auc"] for g in ("real", "real-uw")
                if g in e["groups"] and e["groups"][g]["auc"] is not None]
        return _f(float(np.mean(vals))) if vals else "–"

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
            _f(attr.get("occlusion", {}).get("auc")), _f(attr.get("distractors", {}).get("auc")),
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
    errs = results.get("errors") or []
    return "\n".join(f"* {e.splitlines()[0]}" for e in errs) if errs else "none"


def render_markdown(results, img_prefix=None):
    """results.md: the tables (and plot links when ``img_prefix`` is given)."""
    run = results.get("run", {})
    parts = ["# Tracker evaluation (OPE)", "",
             f"Run {run.get('date', '?')}, {run.get('wall_s', 0) / 60:.1f} min wall time, "
             f"{run.get('jobs', 1)} job(s). Cells are P@20 / success AUC; bold is the best "
             f"AUC of the row.", "", "## Summary", "", summary_table(results), "",
             "## Per sequence", "", sequence_table(results), "",
             "## Per attribute", "", attribute_table(results), ""]
    if results.get("psr_sweep"):
        parts += ["## PSR gate sweep (`mosse4k-hw`)", "", sweep_table(results), ""]
    if results.get("rtl_check"):
        parts += [f"## RTL check (`{RTL_NAME}` against `{RTL_REFERENCE}`)", "",
                  rtl_table(results), "", rtl_summary(results), "", rtl_cycles_text(results),
                  ""]
    parts += ["## Errors", "", error_list(results), ""]
    return "\n".join(parts)


def write_outputs(results, out):
    """results.json, results.md and the plots into ``out``."""
    out = pathlib.Path(out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "results.json").write_text(json.dumps(results, indent=1) + "\n")
    files = write_plots(results, out)
    (out / "results.md").write_text(render_markdown(results))
    return files


# ----------------------------------------------------------------------------
# docs/evaluation.md
# ----------------------------------------------------------------------------

class _Facts(dict):
    """Numbers of a run for the analysis template, by key:

    ``p20|TRACKER|SCOPE``, ``auc|TRACKER|SCOPE``, ``fps|TRACKER|SCOPE``,
    ``fail|TRACKER|SCOPE`` (failures), ``gated|TRACKER|SCOPE``,
    ``off|TRACKER|SEQ`` (first frame more than 20 px off, or "never"),
    ``chosen`` (the run's gate threshold), ``default``
    (:data:`DEFAULT_PSR_THRESHOLD`),
    ``rank|TRACKER|SCOPE`` (by AUC among the trackers run, "2nd of 8"),
    ``best|SCOPE`` (tracker with the best AUC), ``cmp|A|B|SCOPE`` ("above",
    "below" or "level with": A's AUC against B's within 0.01),
    ``psr|TRACKER|clear|Q`` / ``psr|TRACKER|occluded|Q`` (percentile Q of
    the PSR on synthetic frames with the target visible and tracked / at
    least half hidden), ``sweep|METRIC|T|SCOPE`` (METRIC p20, auc or gated; T as in
    ``psr_sweep.by_threshold``, e.g. ``6+hold``), ``sweepbest|SCOPE`` and
    ``hwfps``. SCOPE is ``all``, a group, an
    attribute or a sequence name. A missing figure renders as "n/a".
    """

    def __init__(self, results):
        super().__init__()
        self.r = results

    def _scope(self, name, scope):
        t = self.r["trackers"].get(name)
        if not t or not t.get("available"):
            return None
        if scope == "all":
            return t["mean"]
        if scope in t.get("groups", {}):
            return t["groups"][scope]
        if scope in t.get("attributes", {}):
            return t["attributes"][scope]
        return t["sequences"].get(scope)

    def _ranked(self, scope):
        vals = [(n, self._scope(n, scope)) for n in _available(self.r)]
        vals = [(n, v["auc"]) for n, v in vals if v and v.get("auc") is not None]
        return sorted(vals, key=lambda x: -x[1])

    def __missing__(self, key):
        try:
            return self._lookup(key.split("|"))
        except (KeyError, TypeError, ValueError, IndexError):
            return "n/a"

    def _lookup(self, k):
        kind = k[0]
        if kind == "hwfps":
            return f"{HW_FPS:.0f}"
        if kind == "chosen":
            return f"{self.r['psr_sweep']['chosen']:g}"
        if kind == "default":
            return f"{DEFAULT_PSR_THRESHOLD:g}"
        if kind == "off":
            err = self.r["trackers"][k[1]]["sequences"][k[2]]["center_error_px"]
            far = [i for i, e in enumerate(err) if e > 20]
            return f"frame {far[0] + 1}" if far else "never"
        if kind == "psr":
            return f"{np.percentile(self._psr_pool(k[1], k[2]), float(k[3])):.1f}"
        if kind in ("p20", "auc", "fps", "fail", "gated"):
            v = self._scope(k[1], k[2])
            field_ = dict(p20="precision_20", auc="auc", fps="fps", fail="failures",
                          gated="gated_frames")[kind]
            if kind == "gated" and k[2] == "all":
                return str(self.r["trackers"][k[1]]["gated_frames"])
            x = v[field_]
            return _fps(x) if kind == "fps" else (str(x) if kind in ("fail", "gated")
                                                  else f"{x:.3f}")
        if kind == "rank":
            order = [n for n, _ in self._ranked(k[2])]
            i = order.index(k[1]) + 1
            suffix = {1: "st", 2: "nd", 3: "rd"}.get(i if i < 20 else i % 10, "th")
            return f"{i}{suffix} of {len(order)}"
        if kind == "best":
            n, v = self._ranked(k[1])[0]
            return f"`{n}` ({v:.3f})"
        if kind == "cmp":
            a, b = self._scope(k[1], k[3])["auc"], self._scope(k[2], k[3])["auc"]
            return "level with" if abs(a - b) < 0.01 else ("above" if a > b else "below")
        if kind == "sweep":
            key = k[2].replace("chosen", f"{self.r['psr_sweep']['chosen']:g}")
            e = self.r["psr_sweep"]["by_threshold"][key]
            if k[1] == "gated":
                return f"{100 * e['gated_share']:.1f} %"
            src = self._sweep_scope(e, k[3])
            return f"{src[dict(p20='precision_20', auc='auc')[k[1]]]:.3f}"
        if kind == "sweepbest":
            rows = [e for e in self.r["psr_sweep"]["by_threshold"].values() if not e["hold"]]
            best = max(rows, key=lambda e: self._sweep_scope(e, k[1])["auc"])
            return f"{best['threshold']:g} (AUC {self._sweep_scope(best, k[1])['auc']:.3f})"
        raise KeyError(kind)

    def _psr_pool(self, name, state):
        """PSRs of ``name`` over the synthetic frames in ``state``: ``clear``
        (target fully visible and tracked within 20 px) or ``occluded``
        (at least half hidden)."""
        pool = []
        for s, v in self.r["trackers"][name]["sequences"].items():
            occ = self.r["sequences"][s].get("occlusion")
            if occ is None or "psr" not in v:
                continue
            for k, psr in enumerate(v["psr"], start=1):
                if state == "clear" and occ[k] == 0 and v["center_error_px"][k] <= 20:
                    pool.append(psr)
                elif state == "occluded" and occ[k] >= 0.5:
                    pool.append(psr)
        if not pool:
            raise ValueError("no frames")
        return pool

    @staticmethod
    def _sweep_scope(e, scope):
        if scope == "all":
            return e["mean"]
        for key in ("groups", "attributes", "sequences"):
            if scope in e[key]:
                return e[key][scope]
        raise KeyError(scope)


def _auto_findings(results):
    """Machine-written bullets: where mosse4k-hw ranks, per scope."""
    f = _Facts(results)
    if "mosse4k-hw" not in _available(results):
        return ""
    lines = []
    scopes = [("all", "all sequences")] + [(g, GROUP_TITLES[g]) for g in GROUPS
                                           if _evaluated(results, g)]
    scopes += [(a, a.replace("_", " ")) for a in PLOT_ATTRIBUTES if _evaluated(results,
                                                                                 attribute=a)]
    for scope, label in scopes:
        lines.append(f"* {label}: `mosse4k-hw` AUC {f['auc|mosse4k-hw|' + scope]}, P@20 "
                     f"{f['p20|mosse4k-hw|' + scope]}, {f['rank|mosse4k-hw|' + scope]}; best "
                     f"{f['best|' + scope]}.")
    return "\n".join(lines)


#: Hand-written reading of the PSR sweep; every number comes from the run
#: through :class:`_Facts` keys.
GATE_ANALYSIS = """\
**What the PSR says.** On the synthetic frames where the target is visible
and tracked, the gate-off model's PSR has a median of
{psr|mosse4k-hw-nogate|clear|50} and a 5th percentile of
{psr|mosse4k-hw-nogate|clear|5}; on frames with at least half of the target
hidden its median is {psr|mosse4k-hw-nogate|occluded|50} (95th percentile
{psr|mosse4k-hw-nogate|occluded|95}). The PSR does separate occlusion from
ordinary frames, though the two ranges touch (Bolme et al. report 20..60
while tracking and below 7 at failure); a partly hidden target still gives a
peak.

**Why the gate alone buys little.** At the chosen threshold the gate skips
{sweep|gated|chosen|all} of the frames and moves the AUC on the occlusion
sequences from {sweep|auc|0|occlusion} (gate off) to
{sweep|auc|chosen|occlusion}. Higher thresholds move single sequences by a lot in
both directions (the list above) and the mean by whichever of those events
happen to occur in the suite. The reason is what the hardware does on a
gated frame: the filter is kept, but the window still moves to the
strongest response, which during an occlusion is a peak in the occluder's
texture. The window drifts with the occluder, and the fish is outside the
+-32 px capture range when it reappears. Worse, the gate can make the loss
permanent: once the window is off the target the PSR stays low, every frame
is gated, the filter is never updated again and the window keeps wandering.
Gating more frames therefore trades occlusion robustness for a higher risk
of this absorbing state, and which side wins depends on the sequence. In
this run's list, Car4-uw shows the absorbing case: where the car enters the
shadow of the bridge its PSR drops below the higher thresholds, the filter
stops adapting to the darker car, and the gate stays closed to the end.

**The what-if rows** keep the window where it was on gated frames, which is
what OpenCV's MOSSE does (it returns "not found" before moving when its PSR
is below 5.7). Holding at threshold 6 gives AUC {sweep|auc|6+hold|occlusion}
on the occlusion sequences and {sweep|auc|6+hold|synthetic} on the synthetic
suite, against {sweep|auc|0|occlusion} and {sweep|auc|0|synthetic} with the
gate off; the list above shows where it gains (the sequences lost at an
occlusion) and where it does not (Car4-uw's shadow, where holding still
leaves the filter unadapted). In the PL this is a latch of the previous position when PSR <
threshold (the update is already skipped then); it is the one change this
evaluation recommends. Holding has its own absorbing case (a target that
swims out of the window while hidden is not found again), which a
re-detection on the PS side would cover.

**How the default {default} was chosen.** Thresholds 3..15 were swept on this suite and on
a second draw of it with other seeds (`python -m sim.eval --trackers
mosse4k-hw-nogate mosse4k-hw --psr-sweep 3 5 6 7 8 10 12 15 --seed-offset
1000`, not part of this page's numbers). {default} was the only threshold
that lost no mean AUC on either draw; the higher thresholds that win on one
draw (in this run {sweepbest|synthetic} on the synthetic suite) lost on the
other. With 14 sequences, one sequence that changes its outcome by 0.6 AUC
moves the mean by 0.04, so differences of that size between thresholds are
events, not trends. The chosen threshold thus works as a safety net that
only skips frames without any real peak, and the gate is left in its most
harmless setting until the position hold exists.
"""

#: Hand-written analysis; every number and every comparison word comes from
#: the run through :class:`_Facts` keys.
ANALYSIS = """\
### Where the hardware tracker stands

On the synthetic underwater 4K suite `mosse4k-hw` reaches P@20
{p20|mosse4k-hw|synthetic} and AUC {auc|mosse4k-hw|synthetic}:
{rank|mosse4k-hw|synthetic} by AUC (best {best|synthetic}). Over all
sequences it is {rank|mosse4k-hw|all} (AUC {auc|mosse4k-hw|all}; best
{best|all}): the real sequences pull it down (P@20 {p20|mosse4k-hw|real},
AUC {auc|mosse4k-hw|real}) for the two reasons given below, a fixed box size
on Car4 and the lamp post on Jogging-1.

The bit-exact model is {cmp|mosse4k-hw|mosse4k-float|all} the float64
reference (AUC {auc|mosse4k-hw|all} against {auc|mosse4k-float|all};
"level with" means within 0.01) and follows it sequence by sequence: the
fixed-point datapath costs no accuracy. Against OpenCV's MOSSE (AUC
{auc|opencv-mosse|all}) it is {cmp|mosse4k-hw|opencv-mosse|all}: same
algorithm, but a fixed 64x64 window (+-32 px capture range) instead of a
box-sized one, and tracking that never stops. OpenCV's MOSSE reports failure
on {fail|opencv-mosse|all} frames: below a PSR of 5.7 it neither moves nor
learns, and with a window the size of the ~45x26 px fish its PSR often never
climbs back (snowstorm: {fail|opencv-mosse|snowstorm} of 149 frames).

**Turbidity, colour cast and low contrast: log and normalisation.** Per
sequence: murky_lowcontrast {auc|mosse4k-hw|murky_lowcontrast}
({rank|mosse4k-hw|murky_lowcontrast}), green_cast {auc|mosse4k-hw|green_cast}
({rank|mosse4k-hw|green_cast}), caustic_flicker
{auc|mosse4k-hw|caustic_flicker} ({rank|mosse4k-hw|caustic_flicker}). Haze,
a cast and a contrast loss are, over a 64x64 window, close to one affine map
of the intensities (I = J*t + B*(1-t) with t nearly constant), and caustics
multiply the light. The preprocessing takes the log, which turns gains into
offsets, and normalises each window to zero mean and unit variance, which
removes offset and gain: the filter sees nearly the clear-water input. The
caustics attribute is where this pays most ({auc|mosse4k-hw|caustics},
{rank|mosse4k-hw|caustics}). The attribute means for turbidity
({auc|mosse4k-hw|turbidity}, {rank|mosse4k-hw|turbidity}) and colour cast
({auc|mosse4k-hw|colour_cast}, {rank|mosse4k-hw|colour_cast}) also contain the
underwater-ized real sequences and one failure:

*deep_blue* ({auc|mosse4k-hw|deep_blue} against {best|deep_blue}; first more
than 20 px off at {off|mosse4k-hw|deep_blue}). In strongly attenuating blue
water the red channel carries the least scene signal and mostly sensor
noise, yet the default grey weights (77, 150, 29)/256 still give it 30 %.
The filter slides onto the seabed while its PSR stays high, so nothing
flags the drift; normalisation cannot help, it rescales signal and noise
alike. CSRT and KCF add colour-name features and NanoTrack learned colour
features; MIL (P@20 {p20|opencv-mil|deep_blue}) follows the fish on the same
luma with a discriminative classifier, so the grey signal is weak, not
absent. The grey weights are a
register of the PL: a PS that sets them from the water type or from the
channel statistics of the first window avoids this (a side run of the
bit-exact model with weights (0, 0, 255), `FixedTracker(grey_weights=...)`,
tracked deep_blue to the end; not part of this page's numbers).

**Marine snow.** On snowstorm (snow at strength 2) `mosse4k-hw` has AUC
{auc|mosse4k-hw|snowstorm}, NanoTrack {auc|nanotrack|snowstorm} and MIL
{auc|opencv-mil|snowstorm}, while KCF ({auc|opencv-kcf|snowstorm}, first off
at {off|opencv-kcf|snowstorm}) and CSRT ({auc|opencv-csrt|snowstorm}, at
{off|opencv-csrt|snowstorm}) drift off downward, the way the flakes sink:
their colour-name and HOG features most likely latch onto bright flakes
passing over the fish. The cause is not isolated here; on our side the log
compresses the bright end of the range, so a flake moves a pixel less
against the texture than in linear grey, and the Hanning taper weights the
window's rim, where flakes drift in, toward zero.

**Occlusion and the PSR gate.** Occlusion AUC {auc|mosse4k-hw|occlusion}
({rank|mosse4k-hw|occlusion}; best {best|occlusion}). At the full kelp
occlusion of kelp_occlusion every tracker loses the fish (first more than
20 px off: ours {off|mosse4k-hw|kelp_occlusion}, CSRT
{off|opencv-csrt|kelp_occlusion}, NanoTrack {off|nanotrack|kelp_occlusion});
rock_pass and wreck_school lose it at their full occlusion too. The gate
does not change this, for the reason the gate section gives: the window
follows the occluder. Holding the position while the PSR is low (the
what-if rows) is what would.

**Distractors.** Distractor AUC {auc|mosse4k-hw|distractors}
({rank|mosse4k-hw|distractors}); school_distractors
{auc|mosse4k-hw|school_distractors} ({rank|mosse4k-hw|school_distractors}).
MOSSE's filter is learnt online on this one fish's stripe pattern, phase
and size, and a neighbour with a slightly different pattern correlates
less; the 64x64 window also keeps most of a passing fish out. NanoTrack is
{cmp|nanotrack|mosse4k-hw|distractors} ours here
({auc|nanotrack|distractors}; first more than 20 px off on
school_distractors at {off|nanotrack|school_distractors}): its Siamese
embedding is learnt offline to say "this kind of object", and every fish of
the school looks like the template to it. On wreck_school the loss of all
trackers but CSRT comes at the frame where the full occlusion and a
distractor's crossing coincide (ours {off|mosse4k-hw|wreck_school}).

**Blur and camera shake.** Blur AUC {auc|mosse4k-hw|blur}
({rank|mosse4k-hw|blur}; the attribute includes the underwater-ized real
sequences), blur_chase {auc|mosse4k-hw|blur_chase}
({rank|mosse4k-hw|blur_chase}); camera shake {auc|mosse4k-hw|camera_shake}
({rank|mosse4k-hw|camera_shake}). A few pixels of motion blur low-pass the
target, which a filter trained toward a Gaussian response of sigma 2 px
tolerates. Shake adds jumps of several pixels a frame on top of the fish's
own motion: inside our +-32 px capture range, but beyond the range of
OpenCV's MOSSE, whose window is the 45x26 px box (shaky_cam:
{auc|opencv-mosse|shaky_cam}, first off at {off|opencv-mosse|shaky_cam},
against our {auc|mosse4k-hw|shaky_cam}).

**Box size (Car4).** MOSSE reports a box of the initial size. On Car4 the
car grows as it approaches: `mosse4k-hw` has P@20 {p20|mosse4k-hw|Car4} but
AUC {auc|mosse4k-hw|Car4}, like OpenCV's MOSSE ({auc|opencv-mosse|Car4}),
against CSRT's {auc|opencv-csrt|Car4} and NanoTrack's {auc|nanotrack|Car4},
which estimate the scale. The centre is right, the size is not; precision is
the fairer measure of the localisation. A scale search (a few windows at
other sizes per frame) is the known fix and is not in the hardware.

**Jogging-1.** The jogger (25x101 px) is taller than the 64 px window, so
the filter sees only the torso, and a lamp post hides her completely for a
few frames. Our tracker is first more than 20 px off at
{off|mosse4k-hw|Jogging-1}, as the post passes, then wanders off over the
background to the frame's edge (P@20 {p20|mosse4k-hw|Jogging-1}); KCF loses
her too (P@20 {p20|opencv-kcf|Jogging-1}).
OpenCV's MOSSE (P@20 {p20|opencv-mosse|Jogging-1}) survives because it stops
moving while its PSR is low (and its window is her own box), CSRT
({p20|opencv-csrt|Jogging-1}) and NanoTrack ({p20|nanotrack|Jogging-1})
because they find her again after the post.

**Speed.** Tracker time only, on this machine's CPU with one OpenCV thread a
job: on the 4K suite the bit-exact model runs at
{fps|mosse4k-hw|synthetic} fps (Python integer arithmetic; it is a model,
not an implementation), the float reference at
{fps|mosse4k-float|synthetic}, OpenCV's MOSSE at
{fps|opencv-mosse|synthetic}, KCF {fps|opencv-kcf|synthetic}, CSRT
{fps|opencv-csrt|synthetic}, MIL {fps|opencv-mil|synthetic} and NanoTrack
{fps|nanotrack|synthetic} fps. These figures leave out getting each 4K frame
(24.9 MB of RGB) into memory and converting it, which a CPU tracker also has
to do; and they are as fast as the machine was free (the trackers run in
turn on each frame, so a busy machine slows them all alike: compare them
with each other, not across runs). The hardware processes
one frame per input frame as the video streams through the PL: {hwfps} fps
for 3840x2160 input at 148.5 MHz, whatever the target, the peers' accuracy
or the CPU load, and it leaves the ARM cores free.
"""


def render_docs(results, img_files, img_dir_rel="img"):
    """docs/evaluation.md from a run: protocol, tables, plots, analysis."""
    f = _Facts(results)
    run = results.get("run", {})
    thr = run.get("psr_threshold", DEFAULT_PSR_THRESHOLD)
    rtl = run.get("rtl_status", "not probed")
    sweep = results.get("psr_sweep")
    seqs = results["sequences"]
    n_syn = len(_evaluated(results, "synthetic"))
    n_real = len(_evaluated(results, "real"))
    n_uw = len(_evaluated(results, "real-uw"))
    syn_sizes = sorted({f"{m['size'][0]}x{m['size'][1]}" for m in seqs.values()
                        if m["evaluated"] and m["group"] == "synthetic"})
    syn_frames = sorted({m["frames"] for m in seqs.values()
                         if m["evaluated"] and m["group"] == "synthetic"})

    def img(name, alt):
        return f"![{alt}]({img_dir_rel}/eval_{name})" if name in img_files else ""

    parts = [
        "# Tracker evaluation", "",
        "<!-- Generated by `make eval` (python -m sim.eval ... --docs docs/evaluation.md). "
        "Do not edit: the numbers come from the run; the analysis text is the ANALYSIS "
        "template in sim/eval.py. -->", "",
        f"Run {run.get('date', '?')}: {n_syn} synthetic sequences "
        f"({', '.join(syn_sizes) or '–'}, {'/'.join(map(str, syn_frames)) or '–'} frames), "
        f"{n_real} real OTB sequences and {n_uw} underwater-ized copies; "
        f"{run.get('wall_s', 0) / 60:.1f} min wall time with {run.get('jobs', 1)} "
        f"job(s) on {run.get('cpu_count', '?')} CPU cores (OpenCV {run.get('opencv', '?')}, "
        f"numpy {run.get('numpy', '?')})" + _load_text(run) + ".", "",
        "## Protocol", "",
        "One-pass evaluation (OPE) as in the OTB benchmark: each tracker is initialised "
        "on the ground truth of frame 1 and runs to the end without re-initialisation.",
        "",
        "* **Scored frames.** Every frame is scored, frame 1 included with the "
        "ground-truth box as the prediction (the OTB toolkit's convention).",
        "* **Metrics** (`sim/metrics.py`): precision = share of frames with centre error "
        "<= threshold, reported at 20 px (P@20); success = share of frames with IoU > "
        "threshold over 21 thresholds, reported as its area under the curve (AUC). "
        "Means over sequences average the per-sequence curves (each sequence weighs "
        "the same).",
        "* **Failures.** A tracker reporting failure (`ok == False`), returning a "
        "degenerate box or raising keeps its last box for the frame, and the frame "
        "counts as a failure. Our trackers never report failure; the gated tracker's "
        "skipped updates are counted separately (`gated_frames`).",
        "* **Boxes.** MOSSE trackers report the initial box size centred on the "
        "tracked centre (OpenCV's MOSSE is re-centred so its integer box does not "
        "round the size); the others report their own box.",
        "* **Same frames for all.** Each frame is generated (or decoded) once and fed to "
        "every tracker. OpenCV trackers get BGR uint8 and integer boxes, ours RGB uint8 "
        "and float boxes (`TrackerAdapter` in `sim/eval.py`). Every tracker saw the "
        "native resolution (the `resolution seen` column; `--scale NAME=F` runs a "
        "tracker on a downscaled copy and maps its boxes back). Downscaling was not "
        f"needed: the slowest peers run at {f['fps|opencv-mil|synthetic']} fps (MIL) and "
        f"{f['fps|opencv-csrt|synthetic']} fps (CSRT) on the 4K suite here, so the suite "
        "takes minutes; and in a separate measurement at 1/2 per axis (the command is in "
        "the comment of `DEFAULT_SCALES`) MIL, KCF and OpenCV's MOSSE lost most of their "
        "accuracy on the then ~22x13 px targets while CSRT and NanoTrack got no faster.",
        "* **FPS** is frames over the tracker's own time (`init` + `update` calls), "
        "excluding frame generation or decoding, colour conversion and scaling; a "
        "tracker's mean FPS is its total frames over its total time. Runs use "
        f"{run.get('jobs', 1)} worker process(es) (one sequence each) with "
        f"{run.get('cv_threads') or 'default'} OpenCV thread(s) per process. For our "
        "trackers this is the speed of the Python *model*; the hardware's rate is "
        f"{HW_CLOCK_HZ / 1e6:g} MHz / {HW_CYCLES_PER_FRAME:,} cycles per frame = "
        f"{HW_FPS:.0f} fps for 4K input (the 4K60 raster of 4400 x 2250 pixel clocks "
        "at 4 pixels a clock; the PL processes one frame per input frame), reported "
        f"as `{HW_FPS_KEY}` (constants `HW_*` in `sim/eval.py`).",
        "",
        "## Trackers", "",
        "| name | family | what |", "|---|---|---|"]
    for n, s in TRACKERS.items():
        extra = ""
        if n in ("mosse4k-hw", "mosse4k-float"):
            extra = f" (PSR threshold {thr:g})"
        if n == "mosse4k-rtl":
            chk = results.get("rtl_check")
            if rtl != "available":
                extra = f" – not run: {rtl}"
            elif chk and any(d.get("evaluated") for d in chk.get("sequences", {}).values()):
                extra = " – run on " + ", ".join(k for k, d in chk["sequences"].items()
                                                  if d.get("evaluated"))
        parts.append(f"| `{n}` | {s.family} | {s.description}{extra} |")
    parts += [
        "",
        "`mosse4k-float` uses the same PSR gate as `mosse4k-hw`, so the pair differs "
        "only in arithmetic. `mosse4k-rtl` simulates the emitted RTL cycle by cycle, "
        "orders of magnitude slower than the model, so it runs only on the short RTL "
        "check sequences (below), not on the sequences of the tables. Every tracker is "
        "deterministic run to run except OpenCV's MIL, whose "
        "sampling generator is internal to OpenCV (`cv2.setRNGSeed` does not reach it): "
        "its row changes a little from one run to the next.", "",
        "## Sequences", "",
        "* **Synthetic underwater suite** (`sim/scenes.py`, `SUITE`): fish-like targets "
        "over a seabed with turbidity, colour cast, low contrast, blur, marine snow, "
        "caustics, occlusion, distractors and camera shake, each sequence a subset; "
        "the attributes drive the per-attribute plots.",
        "* **Real sequences** in OTB layout (`../shared/data/otb`: Car4, Jogging-1). "
        "They carry no `attributes.txt`, so they count in no attribute plot.",
        "* **Underwater-ized copies** (`NAME-uw`, `sim/underwater.py`): the scene "
        "generator's own degradation code applied to the real frames (per-channel "
        "attenuation with red absorbed most and backscatter, I = J*t + B*(1-t) over a "
        "seabed-like range map, a green colour cast, camera motion blur, marine snow), "
        "deterministic per (seed, frame); the ground truth is kept and the copies "
        f"inherit the transform's attributes ({', '.join(UW_ATTRIBUTES)}).", "",
        "## Results", "",
        "Cells are P@20 / AUC; bold marks the best AUC of a row.", "",
        "### Summary", "", summary_table(results), "",
        "### Per sequence", "", sequence_table(results), "",
        "### Per attribute", "", attribute_table(results), "",
        "### Plots", "",
        img("overall.png", "precision and success, all sequences"), "",
        img("synthetic.png", "synthetic suite"), "",
        img("real.png", "real sequences"), "",
        img("speed.png", "accuracy against speed"), "",
        "Per attribute:", ""]
    for a in PLOT_ATTRIBUTES:
        if f"attr_{a}.png" in img_files:
            parts += [img(f"attr_{a}.png", a.replace("_", " ")), ""]
    parts += _rtl_docs(results)
    parts += ["## The PSR update gate", ""]
    if sweep:
        parts += [
            f"`mosse4k-hw` skips the filter update on frames whose PSR is below "
            f"{thr:g} (`DEFAULT_PSR_THRESHOLD` in `sim/eval.py`, `--psr-threshold`); the "
            "window still moves to the correlation peak on every frame. Every full "
            "`make eval` re-measures the thresholds below on the same frames (rows other "
            "than 0 and the chosen one are `mosse4k-hw@psr=T` runs; `+ hold` rows are a "
            "what-if that also keeps the previous position on gated frames, which the "
            "hardware does not do):", "",
            sweep_table(results), "",
            "Sequences whose AUC moves by more than 0.02 against the gate off:", "",
            sweep_changes(results), "",
            GATE_ANALYSIS.format_map(f), ""]
    else:
        parts += [f"`mosse4k-hw` uses PSR threshold {thr:g} (this run had no sweep).", ""]
    ref = reference_table(results)
    if ref:
        parts += ["### Check against the reference numbers", "",
                  "The README next to the real sequences lists P@20 / AUC measured "
                  "independently for some of the OpenCV trackers on the full sequences; the "
                  "same trackers through this harness:", "", ref, "",
                  "Agreement here says the harness (frame order, box conventions, scoring) "
                  "matches an independent OPE run; a difference would point at the harness "
                  "or at a tracker's own nondeterminism.", ""]
    parts += ["## Analysis", "", "### Measured, per scope", "", _auto_findings(results), "",
              ANALYSIS.format_map(f), "",
              "## Errors recorded in this run", "", error_list(results), ""]
    return "\n".join(p for p in parts if p is not None)


def _rtl_docs(results):
    """The RTL check section of docs/evaluation.md (nothing without a check)."""
    chk = results.get("rtl_check")
    if not chk:
        return []
    parts = [f"## The RTL against the model (`{RTL_NAME}`)", "",
             f"`{RTL_NAME}` is the emitted Verilog of the whole design (`mosse_tracker`: "
             "video front end, tracker core, register file) under Verilator, driven by the "
             "system test bench (`RtlTracker` in `sim/cosim/rtl_run.py`, `cocotb_tests/"
             "system_tb.py`): every frame streams into the video input at 4 pixels a clock "
             "with the blanking of a raster of its size (CTA-861 4400 x 2250 at 4K), and "
             "the PS's work, initialising the filter and reading the result registers after "
             "the interrupt, runs over AXI4-Lite as the PS does it. It takes seconds to a "
             "minute of simulation a frame (the table), so it runs only on the short RTL check "
             "sequences below (`--rtl-sequences`; `NAME[:N]` is the first N frames of "
             f"NAME), with `{RTL_REFERENCE}` on the same frames as the reference. Neither "
             "run counts in the tables above; the RTL's own P@20 / AUC on these few frames "
             "only shows that it tracks, not how well (that is the model's row).", ""]
    if chk.get("status") != "available":
        parts += [rtl_summary(results), ""]
        return parts
    parts += [rtl_table(results), "", rtl_summary(results), ""]
    if chk.get("agree"):
        parts += ["This is agreement on these frames, not a proof that the two agree on every "
                  "input: it shows that on this content, from the PS's initialisation on, the "
                  "Verilog computes what the bit-exact model the rest of this page evaluates "
                  "computes (the system test of `make test`, `cocotb_tests/test_system.py`, "
                  "checks a few 4K frames the same way).", ""]
    parts += [rtl_cycles_text(results), ""]
    merged = chk.get("merged")
    if merged:
        la = chk.get("loadavg") or {}
        load = (f"; load average {la['start']:g} at the start and {la.get('end', 0):g} at "
                f"the end with {chk.get('jobs', 1)} co-simulation(s) of our own, so a higher "
                f"load means other work shared the cores and the simulation speed is low"
                if la.get("start") is not None else "")
        parts += [f"The RTL check ran on {merged.get('date', '?')}, after the rest of the "
                  f"evaluation, and was merged into its results (`python -m sim.eval "
                  f"--from-results build/eval/results.json --rtl-merge ...`; "
                  f"{chk.get('wall_s', 0) / 60:.1f} min wall time{load}).", ""]
    return parts


def _load_text(run):
    la = run.get("loadavg") or {}
    if la.get("start") is None:
        return ""
    return (f"; load average {la['start']:g} at the start and {la.get('end', 0):g} at the end "
            f"(with {run.get('jobs', 1)} jobs of our own, more means other work shared the "
            f"cores and the FPS figures are low)")


def write_docs(results, out, docs_path):
    """Write ``docs_path`` and copy the plots to ``docs/img/eval_*.png``."""
    docs_path = pathlib.Path(docs_path)
    img_dir = docs_path.parent / "img"
    img_dir.mkdir(parents=True, exist_ok=True)
    for old in img_dir.glob("eval_*.png"):
        old.unlink()
    files = sorted(p.name for p in pathlib.Path(out).glob("*.png"))
    for name in files:
        shutil.copyfile(pathlib.Path(out) / name, img_dir / f"eval_{name}")
    docs_path.write_text(render_docs(results, files))
    return docs_path


# ----------------------------------------------------------------------------
# command line
# ----------------------------------------------------------------------------

def _parse_scale(text):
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
    ap.add_argument("--psr-sweep", type=float, nargs="*", default=None, metavar="T",
                    help=f"also run mosse4k-hw at these thresholds (default on full runs: "
                         f"{' '.join(f'{t:g}' for t in PSR_SWEEP)}; no values: none)")
    ap.add_argument("--psr-hold", type=float, nargs="*", default=None, metavar="T",
                    help=f"what-if runs of mosse4k-hw that also hold the position on gated "
                         f"frames (default on full runs: "
                         f"{' '.join(f'{t:g}' for t in HOLD_SWEEP)}; no values: none)")
    ap.add_argument("--scale", type=_parse_scale, action="append", default=[],
                    metavar="NAME=F", help="run tracker NAME on frames downscaled by F per axis")
    ap.add_argument("--rtl-sequences", nargs="*", default=None, metavar="SEQ[:N]",
                    help=f"RTL check: run {RTL_NAME} and {RTL_REFERENCE} on the first N "
                         f"frames of these sequences (a sequence of the run, an OTB folder "
                         f"name among --sequences, or a synthetic name; default on full "
                         f"runs: {' '.join(DEFAULT_RTL_SEQUENCES)}; --quick or no values: "
                         f"none)")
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


def main(argv=None):
    """Command line; returns the results dict."""
    ap = build_parser()
    a = ap.parse_args(argv)
    explicit_trackers = a.trackers is not None
    if a.trackers is None:
        a.trackers = [n for n, s in TRACKERS.items() if s.default]
    if a.rtl_frames < 2:
        ap.error(f"--rtl-frames {a.rtl_frames}: need at least 2")
    rtl_items = a.rtl_sequences if a.rtl_sequences is not None else (
        [] if a.quick else list(DEFAULT_RTL_SEQUENCES))
    try:
        for item in rtl_items:
            parse_rtl_item(item, a.rtl_frames)
    except ValueError as e:
        ap.error(str(e))
    if a.rtl_merge and not a.from_results:
        ap.error("--rtl-merge needs --from-results JSON (the results to merge into)")
    if a.from_results:
        try:
            results = json.loads(pathlib.Path(a.from_results).read_text())
        except (OSError, ValueError) as e:
            ap.error(f"--from-results {a.from_results}: {e}")
        if a.rtl_merge:
            _merge_from_args(results, a, rtl_items, argv)
        return _write_all(results, a)
    bad = [t for t in a.trackers if t not in TRACKERS]
    if bad:
        ap.error(f"unknown tracker(s) {', '.join(bad)}; known: {', '.join(TRACKERS)}")
    trackers = list(dict.fromkeys(a.trackers))
    if RTL_NAME in trackers and not rtl_items:
        trackers.remove(RTL_NAME)
        if explicit_trackers:
            print(f"{RTL_NAME}: no RTL check sequences (--rtl-sequences; none by default "
                  f"with --quick), not run", file=sys.stderr)
    for name, _ in a.scale:
        if name not in TRACKERS:
            ap.error(f"--scale: unknown tracker {name!r}; known: {', '.join(TRACKERS)}")
    if a.frames is not None and a.frames < 2:
        ap.error(f"--frames {a.frames}: need at least 2 (one to initialise, one to track)")
    if a.jobs < 1:
        ap.error(f"--jobs {a.jobs} must be >= 1")
    if a.psr_threshold < 0:
        ap.error(f"--psr-threshold {a.psr_threshold} must be >= 0")
    if not 0 <= a.uw_strength <= 2:
        ap.error(f"--uw-strength {a.uw_strength} must be in 0..2")
    frames, width, height = a.frames, a.width, a.height
    if a.quick:
        frames = frames or 30
        if width is None and height is None:
            width, height = 1280, 720
    thresholds = a.psr_sweep if a.psr_sweep is not None else (() if a.quick else PSR_SWEEP)
    holds = a.psr_hold if a.psr_hold is not None else (() if a.quick else HOLD_SWEEP)
    if any(t < 0 for t in list(thresholds) + list(holds)):
        ap.error("--psr-sweep/--psr-hold thresholds must be >= 0")
    # The registered trackers already are the sweep's 0 and chosen rows.
    reuse = {0.0: "mosse4k-hw-nogate", a.psr_threshold: "mosse4k-hw"}
    sweep = [(t, False) for t in thresholds if reuse.get(t) not in trackers]
    sweep += [(t, True) for t in holds if t > 0]

    specs = []
    names = set()

    def unique(name):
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
    jobs = min(a.jobs, len(specs))
    cpu = os.cpu_count() or 1
    opts = EvalOptions(psr_threshold=a.psr_threshold, nanotrack_dir=a.nanotrack_dir,
                       scales=tuple(a.scale),
                       cv_threads=(max(1, cpu // jobs) if jobs > 1 else None))
    rtl_specs, rtl_errors = [], []
    if RTL_NAME in trackers:
        rtl_specs, rtl_errors = resolve_rtl_sequences(rtl_items, specs, otb, a.rtl_frames,
                                                      width, height, a.seed_offset)
    results = run_evaluation(specs, trackers, opts, jobs=min(a.jobs, len(specs) +
                                                              len(rtl_specs)),
                             sweep=sweep, progress=not a.no_progress, rtl_specs=rtl_specs,
                             rtl_errors=rtl_errors)
    results["run"]["argv"] = list(sys.argv[1:] if argv is None else argv)
    return _write_all(results, a)


def _merge_from_args(results, a, rtl_items, argv):
    """``--from-results JSON --rtl-merge``: run the RTL check on sequences
    resolved against the saved run (same sources, same PSR threshold) and
    merge it into ``results``."""
    run = results.get("run", {})
    saved = [sp for sp in (_spec_from_meta(k, m) for k, m in results["sequences"].items()
                           if m.get("evaluated")) if sp is not None]
    otb = [pathlib.Path(p) for p in find_sequences(a.sequences)]
    # The threshold of the saved run, so that the reference is its mosse4k-hw.
    thr = run.get("psr_threshold", a.psr_threshold)
    opts = EvalOptions(psr_threshold=thr, nanotrack_dir=a.nanotrack_dir)
    specs, errors = resolve_rtl_sequences(rtl_items, saved, otb, a.rtl_frames, a.width,
                                          a.height, a.seed_offset)
    entry, check = run_rtl_check(specs, opts, jobs=max(1, min(a.jobs, len(specs))),
                                 progress=not a.no_progress, rtl_errors=errors,
                                 main_trackers=results["trackers"])
    merge_rtl_check(results, entry, check, list(sys.argv[1:] if argv is None else argv))
    return results


def _write_all(results, a):
    files = write_outputs(results, a.out)
    out = pathlib.Path(a.out)
    if a.docs:
        write_docs(results, out, a.docs)
    print(summary_table(results))
    for e in results["errors"]:
        print(f"error: {e.splitlines()[0]}", file=sys.stderr)
    print(f"wrote {out / 'results.json'}, {out / 'results.md'} and {len(files)} plots"
          + (f"; {a.docs}" if a.docs else ""))
    return results


if __name__ == "__main__":
    main()
