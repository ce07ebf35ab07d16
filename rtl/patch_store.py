# SPDX-License-Identifier: BSD-2-Clause
"""BRAM PATCH TO PS: the grey patch, written by the PL a pixel at a time and
read by the PS through its AXI BRAM Controller (``BRAM_PORTB``,
:class:`rtl.interfaces.BramPortSignature`, 32-bit, byte address, one clock
read latency, layout of ``rtl/spec/layout.py``)."""

from amaranth import Module, Mux, Signal
from amaranth.lib import wiring
from amaranth.lib.memory import Memory
from amaranth.lib.wiring import In

from .interfaces import BramPortSignature
from .spec.params import FixedParams
from .unused import mark_unused
from rtl.spec.layout import patch_aperture

__all__ = ["PatchStore"]


class PatchStore(wiring.Component):
    """Patch memory: PL byte writes (``sync``), PS word reads (``patch``
    domain, which the top level clocks with ``bram_patch_clk``). PS writes
    are ignored.

    Parameters
    ----------
    params : FixedParams

    Attributes
    ----------
    pl_addr, pl_data, pl_we : In
        The PL's byte write port.
    bram : In(BramPortSignature(32, clock=False))
        The PS port.
    """

    def __init__(self, params=None):
        self.params = p = params or FixedParams()
        if not isinstance(p, FixedParams):
            raise TypeError(f"params must be FixedParams, got {type(p).__name__}")
        self._bytes = p.patch_w * p.patch_h
        self._words = (self._bytes + 3) // 4
        self._abits = (patch_aperture(p) - 1).bit_length()
        super().__init__({
            "pl_addr": In(range(self._bytes)),
            "pl_data": In(8),
            "pl_we": In(1),
            "bram": In(BramPortSignature(32, clock=False)),
        })

    @property
    def address_bits(self):
        """Byte-address bits the PS port decodes (the aperture)."""
        return self._abits

    def elaborate(self, platform):
        m = Module()
        mem = Memory(shape=32, depth=self._words, init=[])
        m.submodules.mem = mem
        wp = mem.write_port(granularity=8)
        lane = self.pl_addr[:2]
        m.d.comb += [
            wp.addr.eq(self.pl_addr >> 2),
            wp.data.eq(self.pl_data.replicate(4)),
            wp.en.eq(Mux(self.pl_we, 1 << lane, 0)),
        ]
        rp = mem.read_port(domain="patch")
        # PATCH TO PS is read-only; the controller's write side and byte lanes are ignored
        ps = self.bram
        mark_unused(m, "ps_port", ps.addr[:2], ps.addr[self._abits:], ps.din, ps.we)
        waddr = ps.addr[2:self._abits]
        ok = Signal()
        m.d.patch += ok.eq(Mux(ps.en, waddr < self._words, ok))
        m.d.comb += [
            rp.addr.eq(waddr),
            rp.en.eq(ps.en),
            ps.dout.eq(Mux(ps.rst | ~ok, 0, rp.data)),
        ]
        return m
