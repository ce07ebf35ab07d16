# SPDX-License-Identifier: BSD-2-Clause
"""The tracker registry: :data:`TRACKERS`, the options every build sees and
the builders (which raise :class:`~sim.eval.adapters.TrackerUnavailable`
when a tracker cannot run here)."""

import importlib
import pathlib
from dataclasses import dataclass

import cv2

from rtl.spec.params import FixedParams

from .adapters import ModelAdapter, OpenCvAdapter, TrackerUnavailable
from .protocol import (COAST_PREFIX, DEFAULT_COAST_THRESHOLD, DEFAULT_NANOTRACK_DIR,
                       DEFAULT_PSR_THRESHOLD, DEFAULT_SCALE_MARGIN, DEFAULT_SCALE_STEP,
                       HOLD_SUFFIX, MARGIN_PREFIX, SWEEP_PREFIX)

#: PSR registers are unsigned fixed point with ``psr_frac`` fraction bits.
PSR_SCALE = 1.0 / FixedParams().psr_scale


@dataclass(frozen=True)
class EvalOptions:
    """Settings every tracker build sees (picklable, sent to the workers).

    Parameters
    ----------
    psr_threshold : float
        Update gate of ``mosse4k-hw``, ``mosse4k-float`` and ``mosse4k-rtl``.
    coast_threshold : float
        Their occlusion hold (``COAST_THRESHOLD``; 0 never coasts).
    scale_step : int
        Their scale search (``SCALE.step`` in 1/1024; 0 turns it off).
    scale_margin : float
        ``SCALE.margin`` (PSR).
    nanotrack_dir : str
        Folder holding NanoTrack's ``backbone.onnx`` and ``head.onnx``.
    scales : tuple of (name, scale)
        Per-tracker downscale overrides.
    cv_threads : int or None
        ``cv2.setNumThreads`` in the workers (None: OpenCV's default).
    rtl_harness : str
        What runs ``mosse4k-rtl``: ``"cxx"``, the C++ Verilator harness in
        process (``sim.cosim.cxx_run.CxxTracker``), or ``"cocotb"``, the
        cocotb system bench in a child process (``sim.cosim.rtl_run.RtlTracker``).
    """
    psr_threshold: float = DEFAULT_PSR_THRESHOLD
    coast_threshold: float = DEFAULT_COAST_THRESHOLD
    scale_step: int = DEFAULT_SCALE_STEP
    scale_margin: float = DEFAULT_SCALE_MARGIN
    nanotrack_dir: str = str(DEFAULT_NANOTRACK_DIR)
    scales: tuple = ()
    cv_threads: int = None
    rtl_harness: str = "cxx"

    def __post_init__(self):
        if self.rtl_harness not in RTL_HARNESSES:
            raise ValueError(f"rtl_harness={self.rtl_harness!r} is not one of {RTL_HARNESSES}")

    def scale_of(self, name):
        """Per-axis downscale of tracker ``name`` (a sweep variant takes its base's)."""
        over = dict(self.scales)
        if name in over:
            return over[name]
        base = name.split("@")[0]
        return over.get(base, DEFAULT_SCALES.get(base, 1.0))


RTL_MISSING = "mosse4k-rtl needs the RTL co-simulation (sim/cosim/rtl_run.py), not built yet"
#: The harnesses that can run ``mosse4k-rtl`` (:attr:`EvalOptions.rtl_harness`), default first.
RTL_HARNESSES = ("cxx", "cocotb")


def _rtl_class(harness=RTL_HARNESSES[0]):
    """The RTL tracker class of ``harness``: ``sim.cosim.cxx_run.CxxTracker``
    (``"cxx"``) or ``sim.cosim.rtl_run.RtlTracker`` (``"cocotb"``), or
    :class:`TrackerUnavailable` saying why not. Both need the RTL
    co-simulation module ``sim/cosim/rtl_run.py`` (the C++ harness takes
    its frame-size check and result type from it)."""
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
    if harness == "cxx":
        try:
            cls = importlib.import_module("sim.cosim.cxx_run").CxxTracker
        except Exception as e:
            raise TrackerUnavailable(f"mosse4k-rtl: sim/cosim/cxx_run.py does not import: "
                                     f"{type(e).__name__}: {e}") from None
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
    """NanoTrack's two ONNX files, or :class:`TrackerUnavailable` naming the missing ones."""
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


def _build_fixed(name, opts, threshold, hold=False, params=None, coast=None, adaptive=True,
                 scale=True, margin=None, position_pass="centre"):
    """The bit-exact model; ``coast`` and ``margin`` None take
    ``opts.coast_threshold`` and ``opts.scale_margin``, ``scale`` False
    turns the scale search off."""
    from ..model import FixedTracker
    coast = opts.coast_threshold if coast is None else coast
    margin = opts.scale_margin if margin is None else margin
    step = opts.scale_step if scale and adaptive else 0
    return ModelAdapter(name, FixedTracker(params, psr_threshold=threshold,
                                           coast_threshold=coast, adaptive=adaptive,
                                           scale_step=step, scale_margin=margin,
                                           position_pass=position_pass),
                        psr_scale=PSR_SCALE, scale=opts.scale_of(name), hold=hold)


def _build_float(name, opts, params=None, grey="fixed", channels=1):
    from sw_ps.float_tracker import FloatTracker
    return ModelAdapter(name, FloatTracker(params, psr_threshold=opts.psr_threshold, grey=grey,
                                           coast_threshold=opts.coast_threshold,
                                           scale_step=opts.scale_step,
                                           scale_margin=opts.scale_margin,
                                           channels=channels),
                        psr_scale=1.0, scale=opts.scale_of(name))


#: The 10-bit grey variants (``FixedParams.grey_bits``), not in the default set.
GREY10 = FixedParams(grey_bits=10)


def _rtl_class_of(opts):
    """:func:`_rtl_class` for ``opts.rtl_harness``; the default harness is
    looked up with no argument (the form stand-ins for the RTL replace)."""
    if opts.rtl_harness == RTL_HARNESSES[0]:
        return _rtl_class()
    return _rtl_class(opts.rtl_harness)


def _build_rtl(name, opts):
    cls = _rtl_class_of(opts)
    # Expected interface: FixedTracker's (init(frame, box), update(frame) ->
    # (ok, box), .last.psr in Q16.16, .last.updated, .last.cycles) and close().
    ad = ModelAdapter(name, cls(psr_threshold=opts.psr_threshold,
                                coast_threshold=opts.coast_threshold,
                                scale_step=opts.scale_step, scale_margin=opts.scale_margin),
                      psr_scale=PSR_SCALE, scale=opts.scale_of(name))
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
    TrackerSpec("mosse4k-hw-fixedwin", "ours", "ablation: bit-exact model at step 1 "
                "(INIT_POS.decim = 0, the fixed 64x64 window at native resolution), no "
                "occlusion hold, same gate",
                lambda n, o: _build_fixed(n, o, o.psr_threshold, coast=0.0, adaptive=False),
                hardware=True),
    TrackerSpec("mosse4k-hw-window", "ours", "ablation: bit-exact model with the "
                "size-adaptive window and sub-pixel peak only (no scale search, no occlusion "
                "hold), same gate",
                lambda n, o: _build_fixed(n, o, o.psr_threshold, coast=0.0, scale=False),
                hardware=True),
    TrackerSpec("mosse4k-hw-scale", "ours", "ablation: bit-exact model with the "
                "size-adaptive window and the scale search (no occlusion hold), same gate",
                lambda n, o: _build_fixed(n, o, o.psr_threshold, coast=0.0), hardware=True),
    TrackerSpec("mosse4k-hw-noscale", "ours", "ablation: bit-exact model with the "
                "size-adaptive window and the occlusion hold (no scale search), same gate",
                lambda n, o: _build_fixed(n, o, o.psr_threshold, scale=False), hardware=True),
    TrackerSpec("mosse4k-hw-winner", "ours", "what-if: bit-exact model with the scale "
                "search's winning pass moving the window (FixedTracker(position_pass="
                "\"winner\")), the position after all three passes; the PL moves it by the "
                "centre pass and publishes it after that pass alone, same gate",
                lambda n, o: _build_fixed(n, o, o.psr_threshold, position_pass="winner"),
                hardware=True),
    TrackerSpec("mosse4k-float", "ours", "float64 reference (sw_ps.float_tracker."
                "FloatTracker) on the bit-exact model's 8-bit grey, same gate", _build_float),
    TrackerSpec("mosse4k-float-grad", "ours", "what-if: mosse4k-float with a gradient-"
                "magnitude channel (FloatTracker(channels=2)), same gate",
                lambda n, o: _build_float(n, o, channels=2), default=False),
    TrackerSpec("mosse4k-hw-grey10", "ours", "bit-exact model elaborated for 10-bit grey "
                "(FixedParams(grey_bits=10)), same gate",
                lambda n, o: _build_fixed(n, o, o.psr_threshold, params=GREY10), hardware=True,
                default=False),
    TrackerSpec("mosse4k-float-grey10", "ours", "float64 reference on the 10-bit grey of "
                "mosse4k-hw-grey10, same gate", lambda n, o: _build_float(n, o, GREY10),
                default=False),
    TrackerSpec("mosse4k-float-luma", "ours", "float64 reference on unrounded grey "
                "((wr*R + wg*G + wb*B) / 256, FloatTracker(grey=\"exact\")), same gate",
                lambda n, o: _build_float(n, o, grey="exact"), default=False),
    TrackerSpec("mosse4k-rtl", "ours", "the emitted Verilog of the whole design under "
                "Verilator in the C++ harness (sim.cosim.cxx_run.CxxTracker; --rtl-harness "
                "cocotb: the cocotb system bench, sim.cosim.rtl_run.RtlTracker), same gate; "
                "only on the RTL check sequences", _build_rtl,
                check=lambda o: _rtl_class_of(o), hardware=True),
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
    if name.startswith(tuple(VARIANTS)):
        return spec_of(name).build(name, opts)
    if name.startswith(SWEEP_PREFIX):
        t, hold = _parse_sweep_name(name)
        return _build_fixed(name, opts, t, hold)
    if name not in TRACKERS:
        raise KeyError(f"unknown tracker {name!r}; known: {', '.join(TRACKERS)}")
    return TRACKERS[name].build(name, opts)


#: The one-register sweeps of ``mosse4k-hw``: name prefix -> (what the
#: number is, the register it sets, the ``_build_fixed`` argument, the sweep).
VARIANTS = {
    COAST_PREFIX: ("coast threshold", "COAST_THRESHOLD", "coast", "coast sweep"),
    MARGIN_PREFIX: ("scale margin", "SCALE.margin", "margin", "margin sweep"),
}


def spec_of(name):
    """The :class:`TrackerSpec` of a registered name, or of a sweep run
    ``mosse4k-hw@coast=T`` / ``mosse4k-hw@margin=M`` (``KeyError`` otherwise)."""
    for prefix, (what, register, arg, sweep) in VARIANTS.items():
        if name.startswith(prefix):
            t = _parse_variant(name, prefix, what)
            return TrackerSpec(name, "ours", f"bit-exact model, {register} {t:g} ({sweep})",
                               lambda n, o: _build_fixed(n, o, o.psr_threshold, **{arg: t}),
                               hardware=True, default=False)
    return TRACKERS[name]


def check_tracker(name, opts):
    """None if ``name`` can run here, else the reason (a string)."""
    if name.startswith((SWEEP_PREFIX, *VARIANTS)):
        return None
    try:
        TRACKERS[name].check(opts)
    except TrackerUnavailable as e:
        return str(e)
    return None


def sweep_name(threshold, hold=False):
    """The tracker name of a sweep run: ``mosse4k-hw@psr=T[+hold]``."""
    return f"{SWEEP_PREFIX}{threshold:g}{HOLD_SUFFIX if hold else ''}"


def coast_name(threshold):
    """The tracker name of a coast sweep run: ``mosse4k-hw@coast=T``."""
    return f"{COAST_PREFIX}{threshold:g}"


def margin_name(margin):
    """The tracker name of a margin sweep run: ``mosse4k-hw@margin=M``."""
    return f"{MARGIN_PREFIX}{margin:g}"


def _parse_variant(name, prefix, what):
    """``<prefix>T`` -> ``T >= 0`` (a clear error for a bad number)."""
    rest = name[len(prefix):]
    try:
        t = float(rest)
    except ValueError:
        raise KeyError(f"tracker {name!r}: {rest!r} is not a {what}") from None
    if not t >= 0:
        raise KeyError(f"tracker {name!r}: the {what} must be >= 0")
    return t


def _parse_sweep_name(name):
    """``mosse4k-hw@psr=T[+hold]`` -> ``(T, hold)``."""
    rest = name[len(SWEEP_PREFIX):]
    hold = rest.endswith(HOLD_SUFFIX)
    return float(rest[:-len(HOLD_SUFFIX)] if hold else rest), hold


# ----------------------------------------------------------------------------
# sequences
