# SPDX-License-Identifier: BSD-2-Clause
"""The bus signatures of rtl/interfaces.py and their flattening to Vivado's
names: members and directions, equality, argument checks, and a pass-through
of a flipped interface with a narrower flat address."""

import pytest
from amaranth import Module
from amaranth.lib import wiring
from amaranth.lib.wiring import In, Out
from amaranth.sim import Simulator

from rtl.interfaces import (AxiLiteSignature, BramPortSignature, VideoStreamSignature,
                            connect_flat, flat_members)


def test_members_and_directions():
    b = BramPortSignature(14)
    assert list(b.members) == ["addr", "clk", "din", "dout", "en", "we", "rst"]
    assert b.members["dout"].flow == In and b.members["addr"].flow == Out
    assert "clk" not in BramPortSignature(clock=False).members
    assert BramPortSignature(64 // 2, 64).members["we"].shape == 8
    v = VideoStreamSignature()
    assert list(v.members) == ["tdata", "tvalid", "tready", "tuser", "tlast"]
    assert v.members["tready"].flow == In and v.members["tdata"].shape == 96
    a = AxiLiteSignature(12)
    assert len(a.members) == 17 and a.members["awaddr"].shape == 12
    assert a.members["rdata"].flow == In and a.members["bready"].flow == Out


def test_equality_by_arguments():
    assert BramPortSignature(14) == BramPortSignature(14)
    assert BramPortSignature(14) != BramPortSignature(15)
    assert BramPortSignature(14).flip() == BramPortSignature(14).flip()
    assert AxiLiteSignature(12) != VideoStreamSignature(12)
    assert repr(AxiLiteSignature(12)) == "AxiLiteSignature(addr_width=12, data_width=32)"


@pytest.mark.parametrize("make,exc,text", [
    (lambda: BramPortSignature(1), ValueError, "addr_width=1"),
    (lambda: BramPortSignature(32, 12), ValueError, "data_width=12"),
    (lambda: BramPortSignature("32"), TypeError, "'32'"),
    (lambda: BramPortSignature(clock=1), TypeError, "clock=1"),
    (lambda: VideoStreamSignature(0), ValueError, "data_width=0"),
    (lambda: AxiLiteSignature(2), ValueError, "addr_width=2"),
    (lambda: AxiLiteSignature(12, 16), ValueError, "data_width=16"),
    (lambda: flat_members("p_", In(1)), TypeError, "signature"),
    (lambda: flat_members(3, In(VideoStreamSignature())), TypeError, "prefix=3"),
])
def test_argument_checks(make, exc, text):
    with pytest.raises(exc) as e:
        make()
    assert text in str(e.value)


class _Mem(wiring.Component):
    """A one-word memory behind a BRAM port without clock (reads ``addr + 1``)."""

    def __init__(self):
        super().__init__({"bram": In(BramPortSignature(32, clock=False))})

    def elaborate(self, platform):
        m = Module()
        m.d.comb += self.bram.dout.eq(self.bram.addr + 1)
        return m


class _Top(wiring.Component):
    def __init__(self):
        self.mem = _Mem()
        super().__init__(flat_members("bram_x_", In(BramPortSignature(10))))

    def elaborate(self, platform):
        m = Module()
        m.submodules.mem = self.mem
        connect_flat(m, self, "bram_x_", self.mem.bram)
        return m


def test_flat_pass_through():
    dut = _Top()
    assert set(dut.signature.members) == {f"bram_x_{n}" for n in
                                          ("addr", "clk", "din", "dout", "en", "we", "rst")}
    assert dut.signature.members["bram_x_dout"].flow == Out
    out = {}

    async def bench(ctx):
        ctx.set(dut.bram_x_addr, 0x3FF)
        out["inner"] = ctx.get(dut.mem.bram.addr)
        out["dout"] = ctx.get(dut.bram_x_dout)

    sim = Simulator(dut)
    sim.add_testbench(bench)
    sim.run()
    # the 10-bit flat address zero-extends into the 32-bit port
    assert out == {"inner": 0x3FF, "dout": 0x400}
