# SPDX-License-Identifier: BSD-2-Clause
"""BRAM A, B and Hc: the coefficient store, with the PS's BRAM port.

Five memories of ``n_coef`` 64-bit words (A real, A imaginary, B, Hc real,
Hc imaginary), each true dual port:

* port A (``sync``): the PL's single read/write port, one address for all
  five memories (``pl_addr``); read data one clock after the address,
  writes per memory (``pl_we_*``);
* port B (``coef`` domain, which the top level clocks with
  ``bram_coef_clk``): ``bram``, the Xilinx ``BRAM_PORTB`` of an AXI BRAM
  Controller (:class:`rtl.interfaces.BramPortSignature`), 32-bit, byte address,
  one clock read latency, in the layout of ``rtl/spec/layout.py``: byte
  ``64*k + 8*part + 4*half``. Parts 0-2 (A, B) are read/write with byte
  enables; parts 4-5 (Hc) are read-only; everything else reads 0; ``rst``
  forces the read data to 0.

The PL writes A and B only while it updates them and Hc only while it
derives it. The PS may write only while the core is idle: ``ps_block``
(``sync``, the core's busy) is synchronised into ``coef`` and, while it is
high, a PS write to A or B is ignored (a 64-bit entry is written as two
32-bit halves, so a write during an update would tear it or be absorbed into
it, and same-address accesses from both ports on unrelated clocks collide
in a real BRAM) and ``ps_refused`` pulses once in ``sync`` (a req/ack
handshake, so a refusal is never lost to the clock crossing). The core
rises ``ps_block`` thousands of clocks before an update touches A and B and
as it starts a derive; a write racing a derive command within the two
synchroniser clocks is the one case not caught, and the PS never sends one
(it writes, then commands).
"""

from amaranth import C, Cat, Module, Mux, Signal, signed
from amaranth.lib import wiring
from amaranth.lib.cdc import FFSynchronizer
from amaranth.lib.memory import Memory
from amaranth.lib.wiring import In, Out

from .interfaces import BramPortSignature
from .spec.memories import ram_attrs
from .spec.params import FixedParams
from .unused import mark_unused
from rtl.spec.layout import PART_A_IM, PART_A_RE, PART_B, PART_H_IM, PART_H_RE, coef_aperture

__all__ = ["CoefStore", "PARTS"]

#: Memory names in part order of the PS layout.
PARTS = (("a_re", PART_A_RE, True), ("a_im", PART_A_IM, True), ("b", PART_B, True),
         ("h_re", PART_H_RE, False), ("h_im", PART_H_IM, False))


class CoefStore(wiring.Component):
    """Coefficient memories with one PL port and one PS (BRAM_PORTB) port.

    Parameters
    ----------
    params : FixedParams

    Attributes
    ----------
    bram : In(BramPortSignature(32, clock=False))
        The PS port (``coef`` domain).
    pl_addr, pl_rd_<part>, pl_wd_<part>, pl_we_<part>
        The PL port (``sync``), ``<part>`` in :data:`PARTS`.
    ps_block : In(1)
        ``sync``: refuse PS writes (the core is busy).
    ps_refused : Out(1)
        ``sync``: one-clock pulse, a PS write was refused.
    """

    def __init__(self, params=None):
        self.params = p = params or FixedParams()
        if not isinstance(p, FixedParams):
            raise TypeError(f"params must be FixedParams, got {type(p).__name__}")
        self._abits = (coef_aperture(p) - 1).bit_length()
        sig = {
            "pl_addr": In(range(p.n_coef)),
            "bram": In(BramPortSignature(32, clock=False)),
            "ps_block": In(1), "ps_refused": Out(1),
        }
        for name, _, _ in PARTS:
            sig[f"pl_rd_{name}"] = Out(signed(p.coef_width))
            sig[f"pl_wd_{name}"] = In(signed(p.coef_width))
            sig[f"pl_we_{name}"] = In(1)
        super().__init__(sig)

    @property
    def address_bits(self):
        """Byte-address bits the PS port decodes (the aperture)."""
        return self._abits

    def elaborate(self, platform):
        m = Module()
        p = self.params
        n = p.n_coef
        kb = (n - 1).bit_length()
        ps = self.bram
        addr = ps.addr
        k = addr[6:6 + kb]
        part = addr[3:6]
        half = addr[2]
        in_range = (addr[6:self._abits] < n) if self._abits > 6 else 1
        # 32-bit words: the byte-lane bits are ignored, and so is all above the aperture
        mark_unused(m, "ps_addr", addr[:2], addr[self._abits:])
        # registered select for the read mux (one clock read latency)
        sel_part = Signal(3)
        sel_half = Signal()
        sel_ok = Signal()
        m.d.coef += [sel_part.eq(Mux(ps.en, part, sel_part)),
                     sel_half.eq(Mux(ps.en, half, sel_half)),
                     sel_ok.eq(Mux(ps.en, in_range, sel_ok))]
        block = self._refusal(m, ps, part, in_range)
        ps_data = {}
        for name, pnum, writable in PARTS:
            mem = Memory(shape=p.coef_width, depth=n, init=[], attrs=ram_attrs("coef"))
            m.submodules[f"mem_{name}"] = mem
            pl_r = mem.read_port()
            pl_w = mem.write_port()
            m.d.comb += [pl_r.addr.eq(self.pl_addr), pl_w.addr.eq(self.pl_addr),
                         pl_w.data.eq(getattr(self, f"pl_wd_{name}")),
                         pl_w.en.eq(getattr(self, f"pl_we_{name}")),
                         getattr(self, f"pl_rd_{name}").eq(pl_r.data)]
            ps_r = mem.read_port(domain="coef")
            m.d.comb += [ps_r.addr.eq(k), ps_r.en.eq(ps.en)]
            ps_data[pnum] = ps_r.data
            if writable:
                ps_w = mem.write_port(domain="coef", granularity=8)
                sel = ps.en & (part == pnum) & in_range & ~block
                m.d.comb += [
                    ps_w.addr.eq(k),
                    ps_w.data.eq(Cat(ps.din, ps.din)),
                    ps_w.en.eq(Mux(sel, Mux(half, Cat(C(0, 4), ps.we), Cat(ps.we, C(0, 4))), 0)),
                ]
        word = Signal(p.coef_width)
        with m.Switch(sel_part):
            for pnum, data in ps_data.items():
                with m.Case(pnum):
                    m.d.comb += word.eq(data)
        m.d.comb += ps.dout.eq(Mux(ps.rst | ~sel_ok, 0, Mux(sel_half, word[32:], word[:32])))
        return m

    def _refusal(self, m, ps, part, in_range):
        """``ps_block`` in the ``coef`` domain (returned), and the refused-write
        event back in ``sync``: ``req`` (coef) holds until ``ack`` (sync)
        has come back, so a one-clock refusal is seen whatever the clocks."""
        block = Signal()
        req, req_s, ack, ack_c = Signal(), Signal(), Signal(), Signal()
        m.submodules.block_cdc = FFSynchronizer(self.ps_block, block, o_domain="coef")
        m.submodules.req_cdc = FFSynchronizer(req, req_s, o_domain="sync")
        m.submodules.ack_cdc = FFSynchronizer(ack, ack_c, o_domain="coef")
        writable = Cat(*[part == pnum for _, pnum, w in PARTS if w]).any()
        refused = ps.en & ps.we.any() & in_range & writable & block
        with m.If(refused):
            m.d.coef += req.eq(1)
        with m.Elif(ack_c):
            m.d.coef += req.eq(0)
        m.d.sync += ack.eq(req_s)
        m.d.comb += self.ps_refused.eq(req_s & ~ack)
        return block

