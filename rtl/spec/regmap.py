# SPDX-License-Identifier: BSD-2-Clause
"""The control and status register map, declared once, as data.

``docs/registers.md`` and the C header of ``make verilog`` are generated from
:data:`REGISTERS`; the PS driver's constants are checked against it in a test;
the AXI4-Lite slave (``rtl/axil_regs.py``) is elaborated from it.

The map depends on the parameters in two ways only, both through
:func:`registers`: ``GREY_WEIGHTS`` resets to ``params.grey_weights`` and
the PSR and PEAK formats follow ``psr_frac`` and ``fft_width``. Offsets and
field widths never change, so the PS driver's constants hold for every
parameter set; :data:`REGISTERS` is the map of the default parameters.

Access kinds
------------
``rw``   read/write; the reset value is the field's ``reset``.
``ro``   read only; writes are accepted and ignored (OKAY).
``w1c``  read; writing 1 to a bit clears it (sticky status).
``wo``   write only, self-clearing strobe bits; reads return 0.

Byte strobes follow AXI: only the bytes whose ``WSTRB`` bit is set are
written (for ``w1c`` and ``wo`` too). Addresses outside the map answer
SLVERR on both channels.
"""

from dataclasses import dataclass

from .params import BOX_SIZE_WIDTH, X_WIDTH, Y_WIDTH, FixedParams

__all__ = ["Field", "Register", "REGISTERS", "registers", "by_name", "ADDR_WIDTH", "ID_VALUE",
           "FRAMING_ERRORS", "ERROR_COUNTER_WIDTH", "DECIM_WIDTH",
           "VELOCITY_WIDTH", "COAST_RATE_WIDTH", "COAST_RATE_RESET", "SCALE_STEP_FRAC",
           "SCALE_STEP_WIDTH", "SCALE_LIMIT_WIDTH", "SCALE_LIMIT_RESET", "SCALE_MARGIN_FRAC",
           "SCALE_MARGIN_WIDTH", "SIZE_WIDTH", "SIZE_FRAC", "SCALE_Z_WIDTH"]

#: Width of the sampling-step fields (``INIT_POS.decim``, ``POSITION.decim``).
DECIM_WIDTH = 3

#: Width of the signed velocity fields (``VELOCITY``); their fraction is
#: ``FixedParams.subpix_frac`` bits.
VELOCITY_WIDTH = 16
#: ``COAST.rate``: the velocity's smoothing in ``1/2**COAST_RATE_WIDTH``; the
#: reset is 5/16 (about 0.3, the rate the float what-if runs used).
COAST_RATE_WIDTH = 4
COAST_RATE_RESET = 5

#: ``SCALE.step``: the scale step in ``1/2**SCALE_STEP_FRAC`` (20 is 1.0195);
#: 0 turns the scale search off.
SCALE_STEP_FRAC = 10
SCALE_STEP_WIDTH = 8
#: ``SCALE.limit``: the largest net number of scale steps from INIT_POS
#: (48 steps of 1.0195 are about 2.5x either way).
SCALE_LIMIT_WIDTH = 7
SCALE_LIMIT_RESET = 48
#: ``SCALE.margin``: the PSR a scale must gain over the current one, Q8.8.
SCALE_MARGIN_FRAC = 8
SCALE_MARGIN_WIDTH = 16
#: ``SIZE``: the box size, unsigned Q12.4 pixels per axis.
SIZE_WIDTH = 16
SIZE_FRAC = 4
#: ``SCALE_STATE.z``: the window's sample step in cells, Q.scale_frac.
SCALE_Z_WIDTH = 16

#: Byte address width of the AXI4-Lite slave (4 KiB window).
ADDR_WIDTH = 12
#: Value of the ID register: "MOS4" in ASCII.
ID_VALUE = 0x4D4F5334

#: The video framing error counters, named once: the key is the front end's
#: port ``err_<key>`` and the models' name, the value the register field that
#: reads the counter.
FRAMING_ERRORS = {
    "early_tlast": ("ERR_TLAST", "early"),
    "late_tlast": ("ERR_TLAST", "late"),
    "missing_sof": ("ERR_SOF", "missing"),
    "mid_sof": ("ERR_SOF", "mid_frame"),
}
#: Width of every framing error counter (they saturate).
ERROR_COUNTER_WIDTH = 16


@dataclass(frozen=True)
class Field:
    name: str
    lsb: int
    width: int
    reset: int = 0
    doc: str = ""

    @property
    def mask(self):
        return ((1 << self.width) - 1) << self.lsb


@dataclass(frozen=True)
class Register:
    name: str
    offset: int
    access: str
    fields: tuple
    doc: str = ""

    def __post_init__(self):
        if self.access not in ("rw", "ro", "w1c", "wo"):
            raise ValueError(f"register {self.name}: access {self.access!r} unknown")
        if self.offset % 4 or not 0 <= self.offset < (1 << ADDR_WIDTH):
            raise ValueError(f"register {self.name}: offset {self.offset:#x} not aligned/in range")
        used = 0
        for f in self.fields:
            if f.lsb < 0 or f.lsb + f.width > 32:
                raise ValueError(f"register {self.name}: field {f.name} outside 32 bits")
            if used & f.mask:
                raise ValueError(f"register {self.name}: field {f.name} overlaps")
            used |= f.mask
            if not 0 <= f.reset < (1 << f.width):
                raise ValueError(f"register {self.name}: field {f.name} reset out of range")

    @property
    def reset(self):
        return sum(f.reset << f.lsb for f in self.fields)

    @property
    def mask(self):
        return sum(f.mask for f in self.fields)

    def field(self, name):
        for f in self.fields:
            if f.name == name:
                return f
        raise KeyError(f"register {self.name} has no field {name!r}")


F = Field
_ERR = ERROR_COUNTER_WIDTH
#: BOX_SIZE's reset side (and so SIZE's).
_BOX_RESET = 64


def registers(params=None):
    """The register map for ``params``.

    Parameters
    ----------
    params : FixedParams or None
        ``None`` is the default parameter set (:data:`REGISTERS`).

    Returns
    -------
    tuple of Register
    """
    if params is None:
        params = FixedParams()
    if not isinstance(params, FixedParams):
        raise TypeError(f"params={params!r} must be a FixedParams")
    # the PSR is unsigned in a 32-bit field, the peak a signed FFT sample
    psr_q = f"Q{32 - params.psr_frac}.{params.psr_frac}"
    peak_q = f"Q{params.fft_width - 1 - params.fft_frac}.{params.fft_frac}"
    return _map(psr_q, peak_q, params.grey_weights, params.subpix_frac)


def _map(psr_q, peak_q, grey, vel_frac):
    """The map with its parameter-dependent parts (formats, grey reset) filled in."""
    return (
        Register("ID", 0x000, "ro", (F("id", 0, 32, ID_VALUE, "constant 0x4D4F5334 ('MOS4')"),),
                 "Identifies the tracker."),
        Register("CONFIG", 0x004, "ro", (
            F("log2_win_w", 0, 4, 0, "log2 of the window width"),
            F("log2_win_h", 4, 4, 0, "log2 of the window height"),
            F("fft_width", 8, 6, 0, "FFT data width in bits"),
            F("coef_width", 14, 7, 0, "coefficient width in bits"),
            F("grey_bits", 21, 5, 0, "grey width in bits (the patch BRAM's pixel format)"),
            F("decim_max", 26, 3, 0, "largest log2 sampling step (INIT_POS.decim)"),
        ), "Elaboration parameters (read back by the PS driver to check it matches)."),
        Register("CONTROL", 0x008, "rw", (
            F("operate", 0, 1, 0, "run the tracker on every frame"),
            F("track", 1, 1, 0, "move the window to the new position"),
            F("update", 2, 1, 0, "update A, B and Hc after tracking"),
            F("box_en", 3, 1, 0, "draw the bounding box on the output video"),
        ), "The paper's operate / track / update flags."),
        Register("COMMAND", 0x00C, "wo", (
            F("capture_patch", 0, 1, 0, "capture the patch around INIT_POS from the next frame "
                                        "of known size"),
            F("h_from_ps", 1, 1, 0, "derive Hc from the A and B the PS wrote"),
            F("soft_reset", 2, 1, 0, "reset the tracking state (the core and the front end's "
                                     "capture); the video and its framing carry on, no beat "
                                     "is dropped"),
            F("start_at_init", 3, 1, 0, "load INIT_POS as the current position (clamped to "
                                        "the frame)"),
        ), "Self-clearing command strobes. A command sent while the core is busy waits "
           "(STATUS.busy) until the core is idle; none is dropped."),
        Register("STATUS", 0x010, "ro", (
            F("busy", 0, 1, 0, "the core is processing, or a command waits for it; "
                               "PS writes to A and B are refused"),
            F("patch_ready", 1, 1, 0, "a patch has been captured since the last capture command"),
            F("h_ready", 2, 1, 0, "Hc has been derived since the last h_from_ps command"),
            F("in_sync", 3, 1, 0, "the video front end is locked to the stream"),
            F("updated", 4, 1, 0, "the last frame updated the filter"),
            F("coasting", 5, 1, 0, "the last frame's PSR was below COAST_THRESHOLD: the "
                                   "position moved by VELOCITY and the filter was not updated"),
        ), "Live state."),
        Register("IRQ_STATUS", 0x014, "w1c", (
            F("frame_done", 0, 1, 0, "a frame's result is ready"),
            F("patch_done", 1, 1, 0, "the patch capture finished"),
            F("h_done", 2, 1, 0, "Hc derivation finished"),
            F("error", 3, 1, 0, "a control-plane flag was set: FLAGS.size_changed, "
                                "pos_clamped or ps_write_refused (docs/recovery.md)"),
            F("position", 4, 1, 0, "a frame's position is ready (POSITION, PEAK, PSR, SIZE, "
                                   "SCALE_STATE, VELOCITY, STATUS.coasting, LATENCY); the "
                                   "update may still run, frame_done follows"),
        ), "Interrupt causes; irq is high while any enabled cause is set (level)."),
        Register("IRQ_ENABLE", 0x018, "rw", (
            F("frame_done", 0, 1, 0, ""), F("patch_done", 1, 1, 0, ""), F("h_done", 2, 1, 0, ""),
            F("error", 3, 1, 0, ""), F("position", 4, 1, 0, ""),
        ), "Interrupt enables."),
        Register("INIT_POS", 0x020, "rw", (
            F("x", 0, X_WIDTH, 0, "initial window centre, x"),
            F("y", 16, Y_WIDTH, 0, "initial window centre, y"),
            F("decim", 28, DECIM_WIDTH, 0, "log2 of the sampling step: each window pixel is the "
                                           "mean of 2^decim x 2^decim frame pixels (values above "
                                           "CONFIG.decim_max are taken as it)"),
        ), "Initial position (window centre, full-resolution pixels) and sampling step, for "
           "the patch capture and start_at_init."),
        Register("POSITION", 0x024, "ro", (
            F("x", 0, X_WIDTH, 0, "current window centre, x"),
            F("y", 16, Y_WIDTH, 0, "current window centre, y"),
            F("decim", 28, DECIM_WIDTH, 0, "current log2 sampling step (set at frame_done)"),
        ), "Current tracked position (full-resolution pixels; x and y set at the position "
           "interrupt) and sampling step."),
        Register("FRAME_COUNT", 0x028, "ro", (F("count", 0, 32, 0, "good frames received"),),
                 "Frame counter."),
        Register("PEAK", 0x02C, "ro", (F("value", 0, 32, 0, f"signed response peak, {peak_q}"),),
                 "Correlation peak of the last frame."),
        Register("PSR", 0x030, "ro", (F("value", 0, 32, 0, f"unsigned {psr_q}"),),
                 "Peak-to-sidelobe ratio of the last frame."),
        Register("PSR_THRESHOLD", 0x034, "rw", (
            F("value", 0, 32, 0, f"update only when PSR >= this ({psr_q}); 0 disables the gate"),),
                 "PSR update gate."),
        Register("CYCLES", 0x038, "ro", (
            F("count", 0, 32, 0, "clocks from start to end of processing"),),
                 "Processing cycles of the last frame."),
        Register("FLAGS", 0x03C, "w1c", (
            F("fft_overflow", 0, 1, 0, "an FFT stage saturated"),
            F("cmul_overflow", 1, 1, 0, "the correlation product saturated"),
            F("coef_saturated", 2, 1, 0, "A or B saturated in an update"),
            F("div_by_zero", 3, 1, 0, "B + reg <= 0 in the division (Hc set to 0)"),
            F("pre_overflow", 4, 1, 0, "a preprocessed sample saturated"),
            F("overrun", 5, 1, 0,
              "a frame's window arrived while the core was busy (frame skipped); frames "
              "of unknown size (before the first complete frame) are never overruns"),
            F("framing", 6, 1, 0, "the video stream had a framing error (see ERR_*)"),
            F("fft_framing", 7, 1, 0, "internal FFT framing error (never expected)"),
            F("size_changed", 8, 1, 0,
              "the frame size changed: the frame captured at the new size was clamped to the "
              "old one (result not valid); re-initialise (IRQ error)"),
            F("pos_clamped", 9, 1, 0,
              "the position (INIT_POS, or one left from an older frame size) lay outside the "
              "frame and was clamped into it (IRQ error)"),
            F("ps_write_refused", 10, 1, 0,
              "the PS wrote A or B while STATUS.busy: the write was ignored (IRQ error)"),
        ), "Sticky error and overflow flags."),
        Register("FRAME_SIZE", 0x040, "ro", (
            F("width", 0, X_WIDTH, 0, "pixels"), F("height", 16, Y_WIDTH, 0, "lines"),
        ), "Size of the last complete frame."),
        Register("ERR_TLAST", 0x044, "ro", (
            F("early", 0, _ERR, 0, "tlast before the line's width"),
            F("late", 16, _ERR, 0, "no tlast at the line's width"),
        ), "Framing error counters (saturating; cleared by FLAGS.framing write-1)."),
        Register("ERR_SOF", 0x048, "ro", (
            F("missing", 0, _ERR, 0, "a frame ran on without start of frame"),
            F("mid_frame", 16, _ERR, 0, "start of frame in mid-frame"),
        ), "Framing error counters (saturating; cleared by FLAGS.framing write-1)."),
        Register("GREY_WEIGHTS", 0x050, "rw", (
            F("r", 0, 8, grey[0], "red weight /256"), F("g", 8, 8, grey[1], "green weight /256"),
            F("b", 16, 8, grey[2], "blue weight /256"),
        ), "RGB to grey weights (sum above 256 saturates)."),
        Register("BOX_COLOUR", 0x054, "rw", (
            F("b", 0, 8, 0, "blue"), F("g", 8, 8, 255, "green"), F("r", 16, 8, 255, "red"),
        ), "Box colour, RGB888."),
        Register("BOX_SIZE", 0x058, "rw", (
            F("w", 0, BOX_SIZE_WIDTH, _BOX_RESET, "box width in pixels"),
            F("h", 16, BOX_SIZE_WIDTH, _BOX_RESET, "box height in pixels"),
            F("thickness", 28, 2, 1, "thickness - 1 (0..3 = 1..4 px)"),
        ), "Box drawn around the position."),
        Register("COAST_THRESHOLD", 0x05C, "rw", (
            F("value", 0, 32, 0, f"coast when PSR < this ({psr_q}); 0 disables coasting"),),
                 "Occlusion hold: below it the frame neither moves to its peak nor updates "
                 "the filter; the window coasts at VELOCITY."),
        Register("COAST", 0x060, "rw", (
            F("rate", 0, COAST_RATE_WIDTH, COAST_RATE_RESET,
              f"velocity smoothing per tracked frame, in 1/{1 << COAST_RATE_WIDTH}"),
        ), "Velocity estimate: v += rate * (displacement - v) on every frame that is not "
           "coasting."),
        Register("VELOCITY", 0x064, "ro", (
            F("x", 0, VELOCITY_WIDTH, 0, f"signed Q{VELOCITY_WIDTH - 1 - vel_frac}.{vel_frac} "
                                         "pixels a frame"),
            F("y", 16, VELOCITY_WIDTH, 0, f"signed Q{VELOCITY_WIDTH - 1 - vel_frac}.{vel_frac} "
                                          "pixels a frame"),
        ), "Smoothed velocity of the window (full-resolution pixels), the coasting step."),
        Register("SCALE", 0x068, "rw", (
            F("step", 0, SCALE_STEP_WIDTH, 0, f"scale step in 1/{1 << SCALE_STEP_FRAC} "
                                              "(each frame also tries z*(1 -/+ step)); 0 turns "
                                              "the scale search off"),
            F("limit", 8, SCALE_LIMIT_WIDTH, SCALE_LIMIT_RESET,
              "largest net number of scale steps from start_at_init (bounds runaway growth)"),
            F("margin", 16, SCALE_MARGIN_WIDTH, 0,
              f"PSR a scale must gain over the current one, Q{16 - SCALE_MARGIN_FRAC}."
              f"{SCALE_MARGIN_FRAC}"),
        ), "Scale search (docs/core.md, \"Scale\"): three tracking passes a frame, the "
           "scale of the highest PSR wins."),
        Register("SIZE", 0x06C, "ro", (
            F("w", 0, SIZE_WIDTH, 0, f"box width, Q{SIZE_WIDTH - SIZE_FRAC}."
                                                   f"{SIZE_FRAC} pixels"),
            F("h", 16, SIZE_WIDTH, 0, f"box height, Q{SIZE_WIDTH - SIZE_FRAC}."
                                                    f"{SIZE_FRAC} pixels"),
        ), "The tracked box size: BOX_SIZE at start_at_init and after reset (and while "
           "SCALE.step is 0), scaled with every scale step (set at frame_done); the box "
           "overlay draws it."),
        Register("SCALE_STATE", 0x070, "ro", (
            F("z", 0, SCALE_Z_WIDTH, 0, "window sample step in cells, Q.scale_frac "
                                        "(CONFIG-independent: 1 << scale_frac is one cell)"),
            F("n", 16, 8, 0, "signed net number of scale steps since start_at_init"),
        ), "The scale search's state (set at frame_done)."),
        Register("LATENCY", 0x074, "ro", (
            F("count", 0, 32, 0, "clocks from the transfer on s_axis_video of the tracking "
                                 "window's last pixel to IRQ_STATUS.position (saturating)"),
        ), "Position latency of the last frame. The tracking window is the W x H cells at "
           "the frame's start position and step, clamped into the frame: its last pixel is "
           "the last one in raster order (docs/core.md, \"Position latency\")."),
    )


REGISTERS = registers()


def by_name(name, registers=REGISTERS):
    """The register called ``name`` (``KeyError`` if none)."""
    for r in registers:
        if r.name == name:
            return r
    raise KeyError(f"no register {name!r}")


def _check_map():
    seen = {}
    for r in REGISTERS:
        if r.offset in seen:
            raise ValueError(f"registers {seen[r.offset]} and {r.name} share {r.offset:#x}")
        seen[r.offset] = r.name
    for name, (reg, fld) in FRAMING_ERRORS.items():
        r = by_name(reg)
        if r.access != "ro" or r.field(fld).width != ERROR_COUNTER_WIDTH:
            raise ValueError(f"framing error {name}: {reg}.{fld} must be a read-only "
                             f"{ERROR_COUNTER_WIDTH}-bit field")


_check_map()
