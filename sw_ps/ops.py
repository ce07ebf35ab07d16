# SPDX-License-Identifier: BSD-2-Clause
"""The operations of the sans-IO PS driver (:mod:`sw_ps.driver`).

A driver sequence is a generator that yields these small objects and
receives each one's result through ``send``; a *runner* carries them out on
some bus: :class:`sw_ps.model_io.ModelRunner` on the Python models,
``sim.cosim.ps_runner.CocotbRunner`` over AXI on the emitted RTL. Results:

==============  ==================================================
op              value sent back
==============  ==================================================
RegRead         ``dict`` of the register's fields (:func:`sw_ps.regs.unpack`)
RegWrite        ``None``
BramRead        the 32-bit word
BramWrite       ``None``
WaitIrq         ``None`` once the interrupt line is high
==============  ==================================================
"""

from dataclasses import asdict, dataclass, field

from . import regs

__all__ = ["RegRead", "RegWrite", "BramRead", "BramWrite", "WaitIrq", "DriverError", "run_sequence",
           "FrameResult", "PORTS", "IRQ_CAUSES"]

#: The two BRAM controllers the PS reaches.
PORTS = ("patch", "coef")
#: Interrupt causes (fields of IRQ_STATUS).
IRQ_CAUSES = regs.FIELDS["IRQ_STATUS"]


class DriverError(RuntimeError):
    """The PL answered other than the driver expects (a missing interrupt,
    a wrong ID or configuration)."""


def _check_reg(name):
    if name not in regs.ACCESS:
        raise ValueError(f"no register {name!r}")


@dataclass(frozen=True)
class RegRead:
    """Read register ``name``; the runner sends back its fields."""
    name: str

    def __post_init__(self):
        _check_reg(self.name)
        if regs.ACCESS[self.name] == "wo":
            raise ValueError(f"register {self.name} is write only")


@dataclass(frozen=True)
class RegWrite:
    """Write register ``name`` with exactly ``fields`` (every other bit 0).

    The word is packed here, once, so that a bad field fails where the
    sequence builds the op, whatever runner carries it out.
    """
    name: str
    fields: dict
    word: int = field(init=False)

    def __post_init__(self):
        _check_reg(self.name)
        if regs.ACCESS[self.name] == "ro":
            raise ValueError(f"register {self.name} is read only")
        if not self.fields:
            raise ValueError(f"RegWrite({self.name!r}) names no field")
        object.__setattr__(self, "word", regs.pack(self.name, self.fields))


def _check_bram(port, addr):
    if port not in PORTS:
        raise ValueError(f"port {port!r} is not one of {PORTS}")
    if not isinstance(addr, int) or addr < 0 or addr % 4:
        raise ValueError(f"BRAM address {addr!r} is not a word-aligned byte address")


@dataclass(frozen=True)
class BramRead:
    """Read the 32-bit word at byte address ``addr`` of BRAM ``port``."""
    port: str
    addr: int

    def __post_init__(self):
        _check_bram(self.port, self.addr)


@dataclass(frozen=True)
class BramWrite:
    """Write ``word`` at byte address ``addr`` of BRAM ``port`` (``strb``: byte enables)."""
    port: str
    addr: int
    word: int
    strb: int = 0xF

    def __post_init__(self):
        _check_bram(self.port, self.addr)
        if not isinstance(self.word, int) or not 0 <= self.word <= 0xFFFFFFFF:
            raise ValueError(f"word {self.word!r} is not 32 bits")
        if not isinstance(self.strb, int) or not 0 <= self.strb <= 0xF:
            raise ValueError(f"strobe {self.strb!r} is not 4 bits")


@dataclass(frozen=True)
class WaitIrq:
    """Wait for the interrupt line, expecting ``cause``.

    ``frames`` bounds the wait in frame periods of the input video (the PL
    answers every command within one frame after the one it acts on). The
    sequence reads IRQ_STATUS itself afterwards: the runner only waits.
    """
    cause: str
    frames: int = 3

    def __post_init__(self):
        if self.cause not in IRQ_CAUSES:
            raise ValueError(f"interrupt cause {self.cause!r} is not one of {IRQ_CAUSES}")
        if not isinstance(self.frames, int) or self.frames < 1:
            raise ValueError(f"frames={self.frames!r} must be a positive int")


@dataclass
class FrameResult:
    """One frame's result as the PS reads it: the position part after the
    ``position`` interrupt; ``cycles``, ``updated``, ``flags`` and the scale
    (``decim``, ``size``, ``z``, ``n``: the scale candidates run after the
    position) after ``frame_done``.

    ``cx, cy`` is the new window centre (full-resolution pixels), ``decim``
    its sampling step's log2 (POSITION.decim), ``peak`` the signed response peak
    (raw, Q7.24), ``psr`` the raw PSR register (Q.psr_frac), ``flags`` the
    FLAGS fields, ``updated`` STATUS.updated, ``cycles`` the CYCLES register.
    """
    cx: int = 0
    cy: int = 0
    decim: int = 0
    peak: int = 0
    psr: int = 0
    cycles: int = 0
    updated: bool = False
    flags: dict = field(default_factory=dict)
    #: STATUS.coasting and VELOCITY (Q.subpix_frac pixels a frame)
    coasting: bool = False
    velocity: tuple = (0, 0)
    #: SIZE (Q12.4 pixels) and SCALE_STATE (z in Q.scale_frac cells, n)
    size: tuple = (0, 0)
    z: int = 0
    n: int = 0
    #: LATENCY: clocks from the tracking window's last pixel to the position interrupt
    latency: int = 0

    def psr_value(self, params):
        """The PSR as a float, from ``params.psr_frac``."""
        return self.psr / params.psr_scale

    def as_dict(self):
        """JSON-ready fields."""
        return asdict(self)


def run_sequence(seq, do, before_wait=None):
    """Run driver sequence ``seq`` to its end with ``do(op)`` carrying out
    each op; returns the sequence's value. The loop of every synchronous
    runner (:class:`sw_ps.model_io.ModelRunner`, the C++ harness's).

    ``before_wait(op)`` is called at every :class:`WaitIrq` before it is
    carried out: where a bench lets the PL act (e.g. feeds a frame).
    """
    value = None
    try:
        while True:
            op = seq.send(value)
            if isinstance(op, WaitIrq) and before_wait is not None:
                before_wait(op)
            value = do(op)
    except StopIteration as stop:
        return stop.value
