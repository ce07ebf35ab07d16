# SPDX-License-Identifier: BSD-2-Clause
"""Harness of the AXI4-Lite register slave (:class:`rtl.axil_regs.AxiLiteRegs`).

The master side is free but assumed to keep the VALID/READY rules of AXI4
(IHI0022 §A3.2.1) on AW, W and AR; the slave is asserted to keep them on B
and R. Counters of the handshakes show that each response follows its
request's handshakes (both AW and W for a write), one response per request,
in order; a two-entry shadow of the decoded addresses checks that a
response says OKAY exactly for a mapped address (and that an unmapped read
returns 0).
"""

from amaranth import Array, Mux, Signal
from amaranth.hdl import Assert, Assume, Cover, Fragment
from amaranth.lib.wiring import In

from ..axil_regs import RESP_OKAY, RESP_SLVERR, AxiLiteRegs
from .props import Harness, formal_module, free, handshake_rules, internal

__all__ = ["AxiLiteHarness"]

CNT = 4


def _mapped(regs, addr):
    """High when byte address ``addr`` is a register of the map (low two bits ignored)."""
    hit = 0
    for r in regs.registers:
        hit = hit | (addr[2:] == r.offset >> 2)
    return hit


class AxiLiteHarness(Harness):
    """AXI4-Lite slave: the channel rules, responses after requests, one per
    request, the right response code.

    Parameters
    ----------
    dut : AxiLiteRegs or None
        Default: the register map of the default parameters.
    codes : bool
        Also check BRESP/RRESP against the address (``docs/formal.md``: by
        BMC only, as k-induction does not close on them).
    """

    def __init__(self, dut=None, *, codes=False):
        super().__init__()
        self.dut = AxiLiteRegs() if dut is None else dut
        self.codes = codes

    def elaborate(self, platform):
        m, pv = formal_module(self.cd)
        frag = Fragment.get(self.dut, platform)
        m.submodules.dut = frag
        dut, bus = self.dut, self.dut.s_axi
        for _path, member, value in dut.signature.flatten(dut):
            if member.flow == In:
                free(m, value)
        for ch, valid, ready, payload in (
                ("aw", bus.awvalid, bus.awready, bus.awaddr),
                ("w", bus.wvalid, bus.wready, [bus.wdata, bus.wstrb]),
                ("ar", bus.arvalid, bus.arready, bus.araddr)):
            handshake_rules(m, pv, valid, ready, payload, check=Assume, name=ch)
        handshake_rules(m, pv, bus.bvalid, bus.bready, bus.bresp, check=Assert, name="b")
        handshake_rules(m, pv, bus.rvalid, bus.rready, [bus.rdata, bus.rresp], check=Assert,
                        name="r")

        hs = {}
        for ch in ("aw", "w", "b", "ar", "r"):
            cnt = hs[ch] = Signal(CNT, name=f"n_{ch}")
            with m.If(getattr(bus, ch + "valid") & getattr(bus, ch + "ready")):
                m.d.sync += cnt.eq(cnt + 1)
        # Requests accepted = responses given + the response pending + the
        # request still held. Each term is 0 or 1 (the slave holds at most one
        # of each), so this says: no response before its AW and W handshakes,
        # none twice, none lost.
        m.d.comb += [
            Assert((hs["aw"] - hs["b"] - bus.bvalid)[:CNT] == ~bus.awready,
                   "AW handshakes != B responses + pending"),
            Assert((hs["w"] - hs["b"] - bus.bvalid)[:CNT] == ~bus.wready,
                   "W handshakes != B responses + pending"),
            Assert((hs["ar"] - hs["r"] - bus.rvalid)[:CNT] == 0,
                   "AR handshakes != R responses + pending"),
        ]
        if self.codes:
            self._responses(m, frag, hs)
        m.d.comb += [
            Cover(bus.bvalid & bus.bready & (hs["b"] == 1)),   # two writes completed
            Cover(bus.rvalid & bus.rready & (hs["r"] == 1)),   # two reads completed
            Cover(bus.bvalid & bus.bready & (bus.bresp == RESP_OKAY)),
            Cover(bus.rvalid & bus.rready & (bus.rresp == RESP_SLVERR)),
        ]
        return m

    def _responses(self, m, frag, hs):
        """BRESP/RRESP (and RDATA of an unmapped read) from the shadow of the
        decoded addresses."""
        dut, bus = self.dut, self.dut.s_axi
        # at most two writes are open (one answered-pending, one held):
        # slot n_aw % 2 takes the next AW, slot n_b % 2 is the one answered next
        w_hit = Array(Signal(name=f"w_hit{k}") for k in range(2))
        with m.If(bus.awvalid & bus.awready):
            m.d.sync += w_hit[hs["aw"][0]].eq(_mapped(dut, bus.awaddr))
        with m.If(bus.bvalid):
            m.d.comb += Assert(bus.bresp == Mux(w_hit[hs["b"][0]], RESP_OKAY, RESP_SLVERR),
                               "BRESP does not match the address")

        # the held AW's decode (internal) agrees with its shadow: induction needs it
        aw_hit = internal(frag, "aw_hit")
        with m.If(~bus.awready):
            m.d.comb += Assert(aw_hit.any() == w_hit[(hs["aw"] - 1)[0]])

        r_hit = Signal()
        with m.If(bus.arvalid & bus.arready):
            m.d.sync += r_hit.eq(_mapped(dut, bus.araddr))
        with m.If(bus.rvalid):
            m.d.comb += Assert(bus.rresp == Mux(r_hit, RESP_OKAY, RESP_SLVERR),
                               "RRESP does not match the address")
            with m.If(~r_hit):
                m.d.comb += Assert(bus.rdata == 0, "an unmapped read returned data")
