"""BRAM PATCH TO PS: the grey patch, written by the PL a pixel at a time and
read by the PS through its AXI BRAM Controller (``BRAM_PORTB``, 32-bit, byte
address, one clock read latency, layout of ``rtl/spec/layout.py``)."""

from amaranth import Module, Mux, Signal
from amaranth.lib import wiring
from amaranth.lib.memory import Memory
from amaranth.lib.wiring import In, Out

from .spec.params import FixedParams
from .unused import mark_unused
from rtl.spec.layout import patch_aperture

__all__ = ["PatchStore"]


class PatchStore(wiring.Component):
    """Patch memory: PL byte writes (``sync``), PS word reads (``patch``
    domain, clocked by ``bram_patch_clk``). PS writes are ignored.

    Parameters
    ----------
    params : FixedParams
    """

    def __init__(self, params=None):
        self.params = p = params or FixedParams()
        self._bytes = p.patch_w * p.patch_h
        self._words = (self._bytes + 3) // 4
        self._abits = (patch_aperture(p) - 1).bit_length()
        super().__init__({
            "pl_addr": In(range(self._bytes)),
            "pl_data": In(8),
            "pl_we": In(1),
            "bram_patch_addr": In(32),
            "bram_patch_din": In(32),
            "bram_patch_dout": Out(32),
            "bram_patch_en": In(1),
            "bram_patch_we": In(4),
            "bram_patch_rst": In(1),
        })

    @property
    def address_bits(self):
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
        mark_unused(m, "ps_port", self.bram_patch_addr[:2], self.bram_patch_addr[self._abits:],
                    self.bram_patch_din, self.bram_patch_we)
        waddr = self.bram_patch_addr[2:self._abits]
        ok = Signal()
        m.d.patch += ok.eq(Mux(self.bram_patch_en, waddr < self._words, ok))
        m.d.comb += [
            rp.addr.eq(waddr),
            rp.en.eq(self.bram_patch_en),
            self.bram_patch_dout.eq(Mux(self.bram_patch_rst | ~ok, 0, rp.data)),
        ]
        return m
