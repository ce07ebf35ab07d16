# SPDX-License-Identifier: BSD-2-Clause
"""The evaluation's protocol constants: the hardware's frame rate, the PSR
gate, the attribute names, the RTL check and the sequence groups.

Everything else in :mod:`sim.eval` takes these from here, so a figure of the
hardware (its clock, its cycles a frame) lives in one place.
"""

import pathlib

from rtl.spec import timing

from ..scenes import ATTRIBUTES

REPO = pathlib.Path(__file__).resolve().parents[2]
SHARED = REPO.parent / "shared"
DEFAULT_NANOTRACK_DIR = SHARED / "models" / "nanotrack"
DEFAULT_OUT = "build/eval"

# ----------------------------------------------------------------------------
# the hardware's frame rate, from rtl/spec/timing.py
# ----------------------------------------------------------------------------

#: PL clock of the video pipeline (Hz): the 4K60 pixel clock (594 MHz) over
#: the 4 pixels the stream carries per clock.
HW_CLOCK_HZ = float(timing.CLOCK_HZ)
#: Clock cycles per 4K60 frame: the CTA-861 3840x2160p60 raster is 4400 x
#: 2250 pixel clocks with blanking, 9 900 000 / 4 pixels a clock. The PL
#: processes one frame per input frame, so this is the input frame time.
HW_CYCLES_PER_FRAME = timing.FRAME_CLOCKS_4K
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

# ----------------------------------------------------------------------------
# the occlusion hold (COAST_THRESHOLD)
# ----------------------------------------------------------------------------

#: COAST_THRESHOLD of ``mosse4k-hw``, ``mosse4k-float`` and ``mosse4k-rtl``:
#: below this PSR the window coasts at the smoothed velocity and the filter
#: is not updated (``docs/core.md``). Chosen by sweeping 4..15 on the
#: developers' sequences with their underwater copies and 6..10 on the
#: synthetic suite (``python -m sim.eval --trackers mosse4k-hw@coast=T ...``):
#: 8 scored best on both; the full run repeats the sweep (the
#: ``mosse4k-hw@coast=T`` rows of ``docs/evaluation.md``). Below 6 almost
#: nothing coasts; above 10 ordinary frames coast and the target is left.
DEFAULT_COAST_THRESHOLD = 8.0
#: Coast thresholds a full run also evaluates, as ``mosse4k-hw@coast=T`` rows.
COAST_SWEEP = (6.0, 7.0, 10.0)
COAST_PREFIX = "mosse4k-hw@coast="

# ----------------------------------------------------------------------------
# the scale search (SCALE)
# ----------------------------------------------------------------------------

#: SCALE.step of ``mosse4k-hw``, ``mosse4k-float`` and ``mosse4k-rtl``, in
#: 1/1024 (20 is a step of 1.0195, the float what-if runs' 1.02); 0 turns the
#: scale search off (``mosse4k-hw-noscale``).
DEFAULT_SCALE_STEP = 20
#: SCALE.margin: the PSR a scale must gain over the current one. Chosen on
#: the developers' sequences (``--scale-margin`` 0, 1, 3: 0.690 / 0.547,
#: 0.883 / 0.694, 0.901 / 0.689 P@20 / AUC on the four real ones; without a
#: margin Jogging-1 is lost); the full run repeats the sweep as
#: ``mosse4k-hw@margin=M`` rows.
DEFAULT_SCALE_MARGIN = 1.0
#: The tracker's settings as ``make eval`` runs ``mosse4k-hw`` (the keyword
#: arguments of ``FixedTracker``, ``run_system`` and ``run_system_cxx``):
#: ``make sim`` and ``make bench`` run the same.
TRACKER_SETTINGS = dict(psr_threshold=DEFAULT_PSR_THRESHOLD,
                        coast_threshold=DEFAULT_COAST_THRESHOLD,
                        scale_step=DEFAULT_SCALE_STEP, scale_margin=DEFAULT_SCALE_MARGIN)
#: Margins a full run also evaluates.
MARGIN_SWEEP = (0.0, 0.5, 2.0)
MARGIN_PREFIX = "mosse4k-hw@margin="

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
#: run's frame size). They run on the C++ harness (``--rtl-harness cxx``,
#: about 2 s a 4K frame; ``cocotb`` is several times slower). Car4 tracks
#: at step 2 (``INIT_POS.decim`` 1), Drone1's tall, growing target at step
#: 4 (decim 2) on 1280x720 frames, reef_haze at 4K.
DEFAULT_RTL_SEQUENCES = ("Car4[:40]", "reef_haze[:8]", "Drone1[:40]")
#: Frames of an ``--rtl-sequences`` entry given without ``[:N]``.
DEFAULT_RTL_FRAMES = 40

GROUPS = ("synthetic", "synthetic-big", "real", "real-uw")
GROUP_TITLES = {"synthetic": "synthetic underwater 4K suite", "real": "real (OTB)",
                "synthetic-big": "synthetic 4K, big targets", "real-uw": "real, underwater-ized"}
#: The big-target group: these suite scenes again with ``target_size`` set
#: to BIG_TARGET_SIZE (boxes of about 240 x 135 px at 4K), named ``<scene>-big``.
BIG_SUITE = ("reef_haze", "kelp_occlusion", "school_distractors", "shaky_cam")
BIG_TARGET_SIZE = 220


