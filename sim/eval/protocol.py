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


