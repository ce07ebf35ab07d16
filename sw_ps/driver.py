# SPDX-License-Identifier: BSD-2-Clause
"""The PS driver, sans IO: every task of the ARM as one sequence of
register and BRAM operations.

Each task is a generator yielding the ops of :mod:`sw_ps.ops` and receiving
their results by ``send``; the same sequence runs on the Python models
(:class:`sw_ps.model_io.ModelRunner`, synchronous) and over AXI on the
emitted RTL (``sim.cosim.ps_runner.CocotbRunner``, async). Fields are packed
only by :mod:`sw_ps.regs`, BRAM words laid out only by
:mod:`rtl.spec.layout`.

Tasks: :func:`check_config`, :func:`configure`, :func:`capture_patch`,
:func:`load_h`, :func:`initialise` (all of these), :func:`start_tracking`,
:func:`read_result`, :func:`recover`; BRAM access :func:`read_patch`,
:func:`write_coefficients`, :func:`read_coefficients`.

The PS writes A and B only while the core is idle (:func:`wait_idle`): the
PL refuses writes while STATUS.busy and sets FLAGS.ps_write_refused, which
:func:`load_h` turns into a :class:`DriverError`. An interrupt for the
``error`` cause (FLAGS.size_changed, pos_clamped, ps_write_refused) is
reported by :func:`expect_irq`; :func:`recover` then clears it and
:data:`RECOVERY` says what to do next (``docs/recovery.md``).

Examples
--------
>>> runner = ModelRunner(buses, ctrl=bus)                       # doctest: +SKIP
>>> patch, coefs = runner.run(initialise(1920, 1080, 64, 64))     # doctest: +SKIP
>>> res = runner.run(read_result())                             # doctest: +SKIP
"""

from rtl.spec import layout
from rtl.spec.params import FixedParams, ilog2
from rtl.spec.regmap import (COAST_RATE_RESET, SCALE_LIMIT_RESET, SCALE_MARGIN_FRAC,
                             SCALE_MARGIN_WIDTH)
from . import regs
from .init import InitConfig, init_filter, quantise_ab, sampling_step
from .model_io import ModelRunner
from .ops import (IRQ_CAUSES, BramRead, BramWrite, DriverError, FrameResult, RegRead, RegWrite,
                  WaitIrq)

__all__ = ["modify_reg", "expect_irq", "check_config", "configure", "read_patch",
           "write_coefficients", "read_coefficients", "compute_ab", "capture_patch", "load_h",
           "initialise", "start_tracking", "read_position", "read_done", "read_result",
           "recover", "psr_threshold_q",
           "wait_idle", "recovery_action", "check_decim", "PsDriver", "COEF_PARTS", "RECOVERY", "ERROR_FLAGS"]

#: Every part of the coefficient BRAM (A, B written by the PS; Hc by the PL).
COEF_PARTS = (layout.PART_A_RE, layout.PART_A_IM, layout.PART_B, layout.PART_H_RE,
              layout.PART_H_IM)


def _params(params):
    params = FixedParams() if params is None else params
    if not isinstance(params, FixedParams):
        raise TypeError(f"params must be FixedParams, got {type(params).__name__}")
    return params


#: The FLAGS that raise the ``error`` interrupt cause.
ERROR_FLAGS = ("size_changed", "pos_clamped", "ps_write_refused")

#: What the PS does after :func:`recover` for each flag (``docs/recovery.md``):
#: ``"continue"`` (tracking goes on, the flag is informational), ``"reload"``
#: (write A and B again while idle, :func:`load_h`), ``"reinitialise"``
#: (:func:`initialise` at the current frame size, INIT_POS in that frame).
RECOVERY = {
    "fft_overflow": "continue", "cmul_overflow": "continue", "coef_saturated": "continue",
    "div_by_zero": "continue", "pre_overflow": "continue",
    "overrun": "continue",               # a frame skipped; the position is the last one
    "framing": "reinitialise", "fft_framing": "reinitialise",
    "size_changed": "reinitialise",      # the new size's first result was not valid
    "pos_clamped": "reinitialise",       # the target is not where the PS put it
    "ps_write_refused": "reload",        # A/B are not what the PS wrote
}
_SEVERITY = ("continue", "reload", "reinitialise")


def recovery_action(flags):
    """The strongest :data:`RECOVERY` action the set ``flags`` (FLAGS fields) call for."""
    unknown = set(flags) - set(RECOVERY)
    if unknown:
        raise ValueError(f"flags {sorted(unknown)} have no recovery action")
    acts = [RECOVERY[f] for f, v in flags.items() if v]
    return max(acts, key=_SEVERITY.index, default="continue")


# -- building blocks ----------------------------------------------------------------


def modify_reg(name, **fields):
    """Read-modify-write of ``rw`` register ``name``: the fields not named keep their value."""
    if regs.ACCESS.get(name) != "rw":
        raise ValueError(f"modify_reg({name!r}): only rw registers can be read-modify-written")
    current = yield RegRead(name)
    yield RegWrite(name, {**current, **fields})


def expect_irq(cause, frames=3, clear=True):
    """Wait for the interrupt, check that ``cause`` is pending, clear it.

    Returns the IRQ_STATUS fields read. Raises :class:`DriverError` when the
    interrupt came for other causes only.
    """
    yield WaitIrq(cause, frames)
    status = yield RegRead("IRQ_STATUS")
    if status["error"] and cause != "error":
        flags = yield RegRead("FLAGS")
        raised = [f for f in ERROR_FLAGS if flags[f]]
        raise DriverError(f"PL error {raised} while waiting for {cause}: run recover()")
    if not status[cause]:
        raise DriverError(f"interrupt without {cause}: IRQ_STATUS {status}")
    if clear:
        yield RegWrite("IRQ_STATUS", {cause: 1})
    return status


def wait_idle(polls=100000):
    """Poll STATUS until the core is idle (its BRAM writes are accepted only
    then); raises :class:`DriverError` after ``polls`` reads."""
    for _ in range(polls):
        status = yield RegRead("STATUS")
        if not status["busy"]:
            return status
    raise DriverError(f"the core is still busy after {polls} STATUS reads: "
                      f"clear CONTROL.operate first")


def _read_words(port, unpack):
    """Sub-sequence: the words ``unpack(read32)`` needs, read with :class:`BramRead`.

    ``unpack`` (a :mod:`rtl.spec.layout` reader) runs twice: once on a
    recorder to learn the addresses it reads, then on the words fetched, so
    the layout stays written in one place only.
    """
    addrs = []
    unpack(lambda a: addrs.append(a) or 0)
    words = {}
    for a in addrs:
        if a not in words:
            words[a] = yield BramRead(port, a)
    return unpack(words.__getitem__)


def read_patch(params=None):
    """The captured patch, read from the patch BRAM: ``(patch_h, patch_w)`` of
    ``params.grey.dtype`` (uint8 for 8-bit grey, uint16 for 10-bit; the
    layout of :func:`rtl.spec.layout.patch_from_words`)."""
    params = _params(params)
    return (yield from _read_words("patch", lambda rd: layout.patch_from_words(rd, params)))


def write_coefficients(a_re, a_im, b, params=None):
    """A and B (half plane, fixed point) into the coefficient BRAM."""
    params = _params(params)
    for addr, word in layout.coef_words(a_re, a_im, b, params):
        yield BramWrite("coef", addr, word)


def read_coefficients(params=None, parts=COEF_PARTS):
    """``{part: object array}`` read back from the coefficient BRAM."""
    params = _params(params)
    return (yield from _read_words(
        "coef", lambda rd: layout.coef_from_words(rd, params, parts)))


def compute_ab(patch, params=None, config=None):
    """Fixed-point half-plane ``(A_re, A_im, B)`` for a patch (no IO)."""
    params = _params(params)
    a, b = init_filter(patch, params, config or InitConfig())
    ar, ai, bq, _ = quantise_ab(a, b, params)
    return ar, ai, bq


def psr_threshold_q(value, params=None):
    """The PSR_THRESHOLD word for a PSR ``value`` (Q.psr_frac, saturated)."""
    params = _params(params)
    if not isinstance(value, (int, float)) or value < 0:
        raise ValueError(f"psr threshold {value!r} must be a number >= 0")
    return min(int(round(value * params.psr_scale)), (1 << params.psr_width) - 1)


def scale_margin_q(value):
    """The SCALE.margin field for a PSR margin ``value`` (Q8.8, saturated)."""
    if not isinstance(value, (int, float)) or value < 0:
        raise ValueError(f"scale margin {value!r} must be a number >= 0")
    top = (1 << SCALE_MARGIN_WIDTH) - 1
    return min(int(round(value * (1 << SCALE_MARGIN_FRAC))), top)


# -- the tasks ------------------------------------------------------------------------


def check_config(params=None):
    """Check ID and the bitstream's CONFIG against ``params``; raises :class:`DriverError`."""
    params = _params(params)
    ident = yield RegRead("ID")
    if ident["id"] != regs.ID_VALUE:
        raise DriverError(f"ID reads {ident['id']:#010x}, not {regs.ID_VALUE:#010x}: "
                          f"no mosse4k at this address")
    cfg = yield RegRead("CONFIG")
    want = dict(log2_win_w=ilog2(params.win_w), log2_win_h=ilog2(params.win_h),
                fft_width=params.fft_width, coef_width=params.coef_width,
                grey_bits=params.grey_bits, decim_max=params.decim_max)
    if cfg != want:
        raise DriverError(f"the bitstream's CONFIG {cfg} is not the driver's {want}")
    return cfg


def check_decim(decim, params=None):
    """``decim`` as an int in ``0..params.decim_max``, or ``ValueError``."""
    top = _params(params).decim_max
    if not isinstance(decim, int) or isinstance(decim, bool) or not 0 <= decim <= top:
        raise ValueError(f"decim={decim!r} must be an int in 0..{top} (CONFIG.decim_max)")
    return decim


def configure(x, y, box_w, box_h, thickness=2, decim=0, params=None):
    """Initial position and sampling step (``INIT_POS``), box and interrupt
    enables (every cause)."""
    if not isinstance(thickness, int) or not 1 <= thickness <= 4:
        raise ValueError(f"thickness={thickness!r} must be 1..4 pixels")
    yield RegWrite("INIT_POS", dict(x=x, y=y, decim=check_decim(decim, params)))
    yield RegWrite("BOX_SIZE", dict(w=box_w, h=box_h, thickness=thickness - 1))
    yield RegWrite("IRQ_ENABLE", {cause: 1 for cause in IRQ_CAUSES})


def capture_patch(params=None):
    """Start at INIT_POS, capture the patch from the next frame and read it.

    The PL captures from the frame after the command: a bench feeds it at
    the :class:`WaitIrq` (the runners' ``before_wait``).
    """
    params = _params(params)
    yield RegWrite("COMMAND", dict(start_at_init=1, capture_patch=1))
    yield from expect_irq("patch_done")
    return (yield from read_patch(params))


def load_h(a_re, a_im, b, params=None):
    """Write A and B while the core is idle and let the PL derive Hc (``h_from_ps``).

    Raises :class:`DriverError` if the PL refused a write (FLAGS.ps_write_refused).
    """
    params = _params(params)
    yield from wait_idle()
    yield from write_coefficients(a_re, a_im, b, params)
    flags = yield RegRead("FLAGS")
    if flags["ps_write_refused"]:
        yield RegWrite("FLAGS", dict(ps_write_refused=1))
        raise DriverError("the PL refused A/B writes (core busy): call load_h again when idle")
    yield RegWrite("COMMAND", dict(h_from_ps=1))
    yield from expect_irq("h_done")


def initialise(x, y, box_w, box_h, params=None, config=None, thickness=2, decim=None):
    """The whole initialisation: check, configure, capture, compute A and B, load Hc.

    ``decim`` is the sampling step's log2 (``INIT_POS.decim``); None
    chooses it from the box (:func:`sw_ps.init.sampling_step`), so that the
    target fills the window whatever its size. The patch the PS reads is in
    cells of that step.

    Returns
    -------
    patch : uint8 array
        The patch the PS read.
    coefs : tuple
        ``(A_re, A_im, B)`` as written.
    """
    params = _params(params)
    yield from check_config(params)
    if decim is None:
        decim = sampling_step(box_w, box_h, params)
    yield from configure(x, y, box_w, box_h, thickness, decim, params)
    patch = yield from capture_patch(params)
    coefs = compute_ab(patch, params, config)
    yield from load_h(*coefs, params)
    return patch, coefs


def start_tracking(psr_threshold=0, track=True, update=True, box=True, coast_threshold=0,
                   coast_rate=COAST_RATE_RESET, scale_step=0, scale_limit=SCALE_LIMIT_RESET,
                   scale_margin=0):
    """PSR gate and occlusion hold (raw register words, see
    :func:`psr_threshold_q`; a coast threshold of 0 never coasts), the
    velocity's smoothing (``COAST.rate``, 1/16), the scale search
    (``SCALE``: step in 1/1024, 0 off; limit in steps; margin the raw Q8.8
    word of :func:`scale_margin_q`) and the control flags."""
    for name, v, bits in (("scale_step", scale_step, 8), ("scale_limit", scale_limit, 7),
                          ("scale_margin", scale_margin, 16)):
        if not isinstance(v, int) or isinstance(v, bool) or not 0 <= v < 1 << bits:
            raise ValueError(f"{name}={v!r} must be an int in 0..{(1 << bits) - 1}")
    yield RegWrite("PSR_THRESHOLD", dict(value=psr_threshold))
    yield RegWrite("COAST_THRESHOLD", dict(value=coast_threshold))
    yield RegWrite("COAST", dict(rate=coast_rate))
    yield RegWrite("SCALE", dict(step=scale_step, limit=scale_limit, margin=scale_margin))
    yield from modify_reg("CONTROL", operate=1, track=int(track), update=int(update),
                          box_en=int(box))


def read_position(frames=3):
    """After a frame's ``position`` interrupt: its :class:`FrameResult`
    without the scale, ``cycles`` and ``updated`` (the scale candidates and
    the update may still be running; :func:`read_done` reads them); the
    interrupt is then cleared."""
    yield from expect_irq("position", frames, clear=False)
    pos = yield RegRead("POSITION")
    peak = yield RegRead("PEAK")
    psr = yield RegRead("PSR")
    status = yield RegRead("STATUS")
    vel = yield RegRead("VELOCITY")
    latency = yield RegRead("LATENCY")
    yield RegWrite("IRQ_STATUS", dict(position=1))
    return FrameResult(cx=pos["x"], cy=pos["y"], peak=peak["value"], psr=psr["value"],
                       coasting=bool(status["coasting"]), velocity=(vel["x"], vel["y"]),
                       latency=latency["count"])


def read_done(res, frames=3):
    """After a frame's ``frame_done`` interrupt: CYCLES, STATUS.updated,
    FLAGS and the frame's scale (POSITION.decim, SIZE, SCALE_STATE) into
    ``res`` (the frame's :func:`read_position` result), which is returned;
    the interrupt is then cleared."""
    yield from expect_irq("frame_done", frames, clear=False)
    cycles = yield RegRead("CYCLES")
    flags = yield RegRead("FLAGS")
    status = yield RegRead("STATUS")
    pos = yield RegRead("POSITION")
    size = yield RegRead("SIZE")
    scale = yield RegRead("SCALE_STATE")
    yield RegWrite("IRQ_STATUS", dict(frame_done=1))
    res.cycles, res.updated, res.flags = cycles["count"], bool(status["updated"]), flags
    res.decim, res.size, res.z, res.n = pos["decim"], (size["w"], size["h"]), scale["z"], scale["n"]
    return res


def read_result(frames=3):
    """A frame's whole :class:`FrameResult`: :func:`read_position`, then
    :func:`read_done`."""
    res = yield from read_position(frames)
    return (yield from read_done(res, frames))


def recover():
    """After an error: stop tracking, soft-reset the core, clear every sticky
    flag and pending interrupt (``error`` too). Returns the FLAGS fields found;
    :func:`recovery_action` of them says what the PS does next (for
    ``size_changed``, initialise again at the new FRAME_SIZE once the front
    end knows it)."""
    flags = yield RegRead("FLAGS")
    yield from modify_reg("CONTROL", operate=0, track=0, update=0)
    yield RegWrite("COMMAND", dict(soft_reset=1))
    # FLAGS.framing also clears the ERR_* counters: always write it
    yield RegWrite("FLAGS", {**{f: 1 for f, v in flags.items() if v}, "framing": 1})
    yield RegWrite("IRQ_STATUS", {cause: 1 for cause in IRQ_CAUSES})
    return flags


class PsDriver:
    """The BRAM half of the initialisation on synchronous buses.

    Parameters
    ----------
    patch_bus, coef_bus
        Buses to the two BRAM controllers (``read32``/``write32``, e.g.
        :class:`sw_ps.model_io.BramBus`).
    params : FixedParams
    config : InitConfig

    Each method runs the sequence of the same name through a
    :class:`ModelRunner`.
    """

    def __init__(self, patch_bus, coef_bus, params=None, config=None):
        self.params = _params(params)
        self.config = config or InitConfig()
        self.patch_bus = patch_bus
        self.coef_bus = coef_bus
        self.runner = ModelRunner({"patch": patch_bus, "coef": coef_bus})

    def read_patch(self):
        return self.runner.run(read_patch(self.params))

    def compute(self, patch):
        """Fixed-point half-plane ``(A_re, A_im, B)`` for a patch."""
        return compute_ab(patch, self.params, self.config)

    def write_coefficients(self, a_re, a_im, b):
        self.runner.run(write_coefficients(a_re, a_im, b, self.params))

    def read_coefficients(self):
        return self.runner.run(read_coefficients(self.params))

    def initialise(self):
        """Read the patch, compute A and B, write them. Returns ``(A_re, A_im, B)``."""
        coefs = self.compute(self.read_patch())
        self.write_coefficients(*coefs)
        return coefs
