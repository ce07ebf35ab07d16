"""PS driver: reads the patch and writes the coefficients over 32-bit buses.

A *bus* is any object with ``read32(addr) -> int`` and ``write32(addr, value,
strb=0xF)``. Here that is :class:`AxiBramController` in front of a memory
model; in the cocotb system test it is an AXI master driving the emulated
controller onto the RTL's ``bram_*`` ports (same driver code, async bus).
"""

import numpy as np

from rtl.spec.params import FixedParams
from rtl.spec import layout
from .init import InitConfig, init_filter, quantise_ab

__all__ = ["AxiBramController", "CoefBramModel", "PatchBramModel", "PsDriver"]


class AxiBramController:
    """The PS's view of Xilinx's AXI BRAM Controller (32-bit, single port).

    Byte addresses are offsets into the controller's aperture; accesses must
    be word aligned and inside the aperture. ``strb`` carries the AXI write
    strobes (one bit a byte).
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
        self.words = {a >> 2: w for a, w in layout.patch_words(patch)}

    def read_word(self, index):
        return self.words.get(index, 0)

    def write_word(self, index, value, strb):
        pass  # read-only from the PS: writes are ignored, as in the RTL


class CoefBramModel:
    """Behaviour of the PL's coefficient BRAM port over half-plane arrays.

    ``a_re``, ``a_im``, ``b`` are writable, ``h_re``, ``h_im`` read-only;
    everything else reads as zero and ignores writes.
    """

    def __init__(self, params):
        self.params = params
        shape = (params.win_h, params.half_w)
        self.parts = {p: np.zeros(shape, dtype=object) for p in
                      (layout.PART_A_RE, layout.PART_A_IM, layout.PART_B,
                       layout.PART_H_RE, layout.PART_H_IM)}
        for arr in self.parts.values():
            arr[...] = 0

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
        part, v, u, half = d
        old = int(self.parts[part][v, u]) & ((1 << 64) - 1)
        word = (old >> (32 * half)) & 0xFFFFFFFF
        for byte in range(4):
            if strb >> byte & 1:
                m = 0xFF << (8 * byte)
                word = (word & ~m) | (value & m)
        new = (old & ~(0xFFFFFFFF << (32 * half))) | (word << (32 * half))
        self.parts[part][v, u] = new - (1 << 64) if new >> 63 else new


class PsDriver:
    """Filter initialisation as the ARM runs it.

    Parameters
    ----------
    patch_bus, coef_bus
        Buses to the two BRAM controllers.
    params : FixedParams
    config : InitConfig
    """

    def __init__(self, patch_bus, coef_bus, params=None, config=None):
        self.params = params or FixedParams()
        self.config = config or InitConfig()
        self.patch_bus = patch_bus
        self.coef_bus = coef_bus

    def read_patch(self):
        return layout.patch_from_words(self.patch_bus.read32, self.params)

    def compute(self, patch):
        """Fixed-point half-plane ``(A_re, A_im, B)`` for a patch."""
        a, b = init_filter(patch, self.params, self.config)
        ar, ai, bq, _ = quantise_ab(a, b, self.params)
        return ar, ai, bq

    def write_coefficients(self, a_re, a_im, b):
        for addr, word in layout.coef_words(a_re, a_im, b, self.params):
            self.coef_bus.write32(addr, word)

    def read_coefficients(self):
        return layout.coef_from_words(self.coef_bus.read32, self.params)

    def initialise(self):
        """Read the patch, compute A and B, write them. Returns ``(A_re, A_im, B)``."""
        patch = self.read_patch()
        ar, ai, bq = self.compute(patch)
        self.write_coefficients(ar, ai, bq)
        return ar, ai, bq
