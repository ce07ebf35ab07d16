# SPDX-License-Identifier: BSD-2-Clause
"""BRAM PATCH TO PS: the grey patch, written by the PL a pixel at a time and
read by the PS through its AXI BRAM Controller (``BRAM_PORTB``,
:class:`rtl.interfaces.BramPortSignature`, 32-bit, byte address, one clock
read latency, layout of ``rtl/spec/layout.py``: four 8-bit pixels a word, or
two 10-bit pixels in 16-bit halves)."""

from amaranth import Cat, Module, Mux, Signal
from amaranth.lib import wiring
from amaranth.lib.memory import Memory
from amaranth.lib.wiring import In

from .interfaces import BramPortSignature
from .spec.layout import WORD_BYTES, patch_aperture, patch_pixels_per_word, patch_word_count
from .spec.memories import ram_attrs
from .spec.params import FixedParams, ilog2
from .unused import mark_unused

__all__ = ["PatchStore"]


class PatchStore(wiring.Component):
    """Patch memory: PL pixel writes (``sync``), PS word reads (``patch``
    domain, which the top level clocks with ``bram_patch_clk``). PS writes
    are ignored.

    The memory holds only the grey bits of each pixel, ``pixels_per_word *
    grey_bits`` a word (32 for 8-bit grey, 20 for 10-bit); the read port
    zero-extends each pixel to its byte or half-word of the PS's 32-bit word.

    Parameters
    ----------
    params : FixedParams

    Attributes
    ----------
    pl_addr, pl_data, pl_we : In
        The PL's pixel write port: ``pl_addr`` the pixel index
        ``y * patch_w + x``, ``pl_data`` its ``grey_bits`` of grey.
    bram : In(BramPortSignature(32, clock=False))
        The PS port.
    """

    def __init__(self, params=None):
        self.params = p = params or FixedParams()
        if not isinstance(p, FixedParams):
            raise TypeError(f"params must be FixedParams, got {type(p).__name__}")
        self._pixels = p.patch_w * p.patch_h
        self._ppw = patch_pixels_per_word(p)
        self._words = patch_word_count(p)
        self._abits = (patch_aperture(p) - 1).bit_length()
        super().__init__({
            "pl_addr": In(range(self._pixels)),
            "pl_data": In(p.grey_bits),
            "pl_we": In(1),
            "bram": In(BramPortSignature(8 * WORD_BYTES, clock=False)),
        })

    @property
    def address_bits(self):
        """Byte-address bits the PS port decodes (the aperture)."""
        return self._abits

    def elaborate(self, platform):
        m = Module()
        gb, ppw = self.params.grey_bits, self._ppw
        mem = Memory(shape=ppw * gb, depth=self._words, init=[], attrs=ram_attrs("patch"))
        m.submodules.mem = mem
        wp = mem.write_port(granularity=gb)
        lane_bits = ilog2(ppw)
        lane = self.pl_addr[:lane_bits]
        m.d.comb += [
            wp.addr.eq(self.pl_addr >> lane_bits),
            wp.data.eq(self.pl_data.replicate(ppw)),
            wp.en.eq(Mux(self.pl_we, 1 << lane, 0)),
        ]
        rp = mem.read_port(domain="patch")
        # PATCH TO PS is read-only; the controller's write side and byte lanes are ignored
        ps = self.bram
        byte_bits = ilog2(WORD_BYTES)
        mark_unused(m, "ps_port", ps.addr[:byte_bits], ps.addr[self._abits:], ps.din, ps.we)
        waddr = ps.addr[byte_bits:self._abits]
        ok = Signal()
        m.d.patch += ok.eq(Mux(ps.en, waddr < self._words, ok))
        # each pixel zero-extended to its byte (8-bit) or 16-bit half (10-bit)
        slot = 8 * WORD_BYTES // ppw
        pixels = []
        for k in range(ppw):
            px = Signal(slot, name=f"ps_px{k}")
            m.d.comb += px.eq(rp.data[k * gb:(k + 1) * gb])
            pixels.append(px)
        word = Cat(*pixels)
        m.d.comb += [
            rp.addr.eq(waddr),
            rp.en.eq(ps.en),
            ps.dout.eq(Mux(ps.rst | ~ok, 0, word)),
        ]
        return m
