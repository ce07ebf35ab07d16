# SPDX-License-Identifier: BSD-2-Clause
"""The Python models the PS driver runs against, and the synchronous runner.

:class:`BramBus` puts a 32-bit bus in front of the two BRAM models
(:class:`PatchBramModel`, :class:`CoefBramModel`); :class:`ModelRunner`
carries out the sans-IO sequences of :mod:`sw_ps.driver` on such buses and
on any register bus (``read32``/``write32``, e.g. a register-file model).
The RTL's counterpart is ``sim.cosim.ps_runner.CocotbRunner``.
"""

import numpy as np

from rtl.spec import layout
from . import regs
from .ops import BramRead, BramWrite, DriverError, RegRead, RegWrite, WaitIrq, run_sequence

__all__ = ["BramBus", "CoefBramModel", "PatchBramModel", "ModelRunner", "model_buses"]


class BramBus:
    """A 32-bit bus onto a BRAM model, as the PS sees Xilinx's AXI BRAM
    Controller (single port) in front of it.

    Parameters
    ----------
    memory : PatchBramModel or CoefBramModel
        Anything with ``read_word(index)`` and ``write_word(index, value, strb)``.
    aperture : int
        Size in bytes of the controller's address range (a power of two).

    Byte addresses are offsets into the aperture; accesses must be word
    aligned and inside it. ``strb`` carries the AXI write strobes (one bit a
    byte). (The cocotb emulation of the controller itself, in front of the
    RTL, is ``sim.cosim.bram_ctrl.AxiBramController``.)
    """

    def __init__(self, memory, aperture):
        if aperture <= 0 or aperture & (aperture - 1):
            raise ValueError(f"aperture {aperture} must be a power of two")
        self.memory = memory
        self.aperture = aperture

    def _check(self, addr):
        if not isinstance(addr, (int, np.integer)):
            raise TypeError(f"address {addr!r} must be an int")
        if addr % 4:
            raise ValueError(f"address {addr:#x} is not 32-bit aligned")
        if not 0 <= addr < self.aperture:
            raise ValueError(f"address {addr:#x} is outside the {self.aperture:#x}-byte aperture")

    def read32(self, addr):
        self._check(addr)
        return self.memory.read_word(addr >> 2) & 0xFFFFFFFF

    def write32(self, addr, value, strb=0xF):
        self._check(addr)
        if not 0 <= int(value) <= 0xFFFFFFFF:
            raise ValueError(f"value {value!r} is not a 32-bit word")
        if not 0 <= strb <= 0xF:
            raise ValueError(f"strobe {strb!r} is not 4 bits")
        self.memory.write_word(addr >> 2, int(value), strb)


class PatchBramModel:
    """Behaviour of the PL's patch BRAM port: read-only words of a patch."""

    def __init__(self, params):
        self.params = params
        self.words = {}

    def load(self, patch):
        self.words = {a >> 2: w for a, w in layout.patch_words(patch, self.params)}

    def read_word(self, index):
        return self.words.get(index, 0)

    def write_word(self, index, value, strb):
        pass  # read-only from the PS: writes are ignored, as in the RTL


class CoefBramModel:
    """Behaviour of the PL's coefficient BRAM port over half-plane arrays.

    ``a_re``, ``a_im``, ``b`` are writable, ``h_re``, ``h_im`` read-only;
    everything else reads as zero and ignores writes. While ``busy`` (the
    core's STATUS.busy) a write to A or B is ignored and sets ``refused``
    (FLAGS.ps_write_refused), as the PL does.
    """

    def __init__(self, params):
        self.params = params
        shape = (params.win_h, params.half_w)
        self.parts = {p: np.zeros(shape, dtype=object) for p in
                      (layout.PART_A_RE, layout.PART_A_IM, layout.PART_B,
                       layout.PART_H_RE, layout.PART_H_IM)}
        for arr in self.parts.values():
            arr[...] = 0
        self.busy = False
        self.refused = False

    def _decode(self, index):
        k, rest = divmod(index, layout.ENTRY_BYTES // 4)
        part, half = divmod(rest, 2)
        if k >= self.params.n_coef or part not in self.parts:
            return None
        v, u = divmod(k, self.params.half_w)
        return part, v, u, half

    def read_word(self, index):
        d = self._decode(index)
        if d is None:
            return 0
        part, v, u, half = d
        val = int(self.parts[part][v, u]) & ((1 << 64) - 1)
        return (val >> (32 * half)) & 0xFFFFFFFF

    def write_word(self, index, value, strb):
        d = self._decode(index)
        if d is None or d[0] not in layout.WRITABLE_PARTS:
            return
        if self.busy:
            self.refused = True
            return
        part, v, u, half = d
        old = int(self.parts[part][v, u]) & ((1 << 64) - 1)
        word = (old >> (32 * half)) & 0xFFFFFFFF
        for byte in range(4):
            if strb >> byte & 1:
                m = 0xFF << (8 * byte)
                word = (word & ~m) | (value & m)
        new = (old & ~(0xFFFFFFFF << (32 * half))) | (word << (32 * half))
        self.parts[part][v, u] = new - (1 << 64) if new >> 63 else new


def model_buses(params):
    """``(patch_memory, coef_memory, {"patch": BramBus, "coef": BramBus})`` for ``params``."""
    pmem, cmem = PatchBramModel(params), CoefBramModel(params)
    return pmem, cmem, {"patch": BramBus(pmem, layout.patch_aperture(params)),
                        "coef": BramBus(cmem, layout.coef_aperture(params))}


class ModelRunner:
    """Carries out driver sequences synchronously on Python buses.

    Parameters
    ----------
    brams : dict
        ``{"patch": bus, "coef": bus}``; buses have ``read32(addr)`` and
        ``write32(addr, value, strb=0xF)`` (e.g. :class:`BramBus`). A port
        may be missing when no sequence run uses it.
    ctrl : object or None
        The register bus (same interface, offsets of :mod:`sw_ps.regs`).
    irq : callable or None
        ``irq() -> bool``, the interrupt line; without it a wait reads
        IRQ_STATUS and IRQ_ENABLE (the line is their AND, level).

    Examples
    --------
    >>> patch = ModelRunner(buses).run(driver.read_patch(params))   # doctest: +SKIP
    """

    def __init__(self, brams, ctrl=None, irq=None):
        if not isinstance(brams, dict):
            raise TypeError(f"brams must be a dict port -> bus, got {type(brams).__name__}")
        self.brams = brams
        self.ctrl = ctrl
        self.irq = irq

    def _bus(self, port):
        bus = self.brams.get(port)
        if bus is None:
            raise ValueError(f"this runner has no {port!r} BRAM bus")
        return bus

    def _irq_line(self):
        if self.irq is not None:
            return bool(self.irq())
        st = self.ctrl.read32(regs.offset("IRQ_STATUS"))
        en = self.ctrl.read32(regs.offset("IRQ_ENABLE"))
        return bool(st & en)

    def do(self, op):
        """Carry out one op; returns what the sequence receives."""
        if isinstance(op, (RegRead, RegWrite)) and self.ctrl is None:
            raise ValueError(f"{op!r} needs a register bus (ctrl)")
        if isinstance(op, RegRead):
            return regs.unpack(op.name, self.ctrl.read32(regs.offset(op.name)))
        if isinstance(op, RegWrite):
            self.ctrl.write32(regs.offset(op.name), op.word)
            return None
        if isinstance(op, BramRead):
            return int(self._bus(op.port).read32(op.addr)) & 0xFFFFFFFF
        if isinstance(op, BramWrite):
            self._bus(op.port).write32(op.addr, op.word, op.strb)
            return None
        if isinstance(op, WaitIrq):
            # no time passes in the models: whatever the PL does has been done
            if not self._irq_line():
                raise DriverError(f"no interrupt ({op.cause} expected)")
            return None
        raise TypeError(f"a driver sequence yielded {op!r}, not a driver op")

    def run(self, seq, before_wait=None):
        """Run sequence ``seq`` to its end; returns its value.

        ``before_wait(op)`` is called at every :class:`WaitIrq` before it is
        carried out: where a bench lets the PL act (e.g. feeds a frame).
        """
        return run_sequence(seq, self.do, before_wait)
