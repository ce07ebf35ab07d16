# SPDX-License-Identifier: BSD-2-Clause
"""Emulation of Xilinx's AXI BRAM Controller for cocotb.

An AXI4-Lite slave (cocotbext-axi ``AxiLiteSlave`` with this module's
target) that turns each beat into ``BRAM_PORTB`` cycles on the design's
``bram_<name>_*`` ports, as the real controller does with a BRAM of read
latency 1: for a write, ``en``, ``we`` (byte enables from ``WSTRB``),
``addr`` (the byte address of the word) and ``din`` for one clock; for a
read, ``en`` with ``we = 0`` for one clock and ``dout`` taken on the next.
"""

from cocotb.triggers import ReadOnly, RisingEdge
from cocotbext.axi import AxiLiteBus, AxiLiteSlave

__all__ = ["BramPortTarget", "AxiBramController", "AsyncBus"]


class BramPortTarget:
    """The BRAM side of the controller: drives ``bram_<name>_*``."""

    def __init__(self, dut, name, clock):
        self.clock = clock
        self.addr = getattr(dut, f"bram_{name}_addr")
        self.din = getattr(dut, f"bram_{name}_din")
        self.dout = getattr(dut, f"bram_{name}_dout")
        self.en = getattr(dut, f"bram_{name}_en")
        self.we = getattr(dut, f"bram_{name}_we")
        self.rst = getattr(dut, f"bram_{name}_rst")
        for s in (self.addr, self.din, self.en, self.we, self.rst):
            s.value = 0
        self.width = len(self.addr)

    async def _cycle(self, addr, we, din):
        await RisingEdge(self.clock)
        self.addr.value = addr & ((1 << self.width) - 1)
        self.we.value = we
        self.din.value = din
        self.en.value = 1
        await RisingEdge(self.clock)
        self.en.value = 0
        self.we.value = 0

    async def write(self, address, data):
        word = address & ~3
        lane = address & 3
        val = 0
        we = 0
        for i, b in enumerate(data):
            val |= b << (8 * (lane + i))
            we |= 1 << (lane + i)
        await self._cycle(word, we, val)

    async def read(self, address, length):
        out = bytearray()
        word = address & ~3
        while len(out) < length + (address & 3):
            await self._cycle(word, 0, 0)
            await ReadOnly()
            out += int(self.dout.value).to_bytes(4, "little")
            word += 4
        start = address & 3
        return bytes(out[start:start + length])


class AxiBramController:
    """AXI4-Lite slave on ``s_axi_<name>_*`` driving ``bram_<name>_*``."""

    def __init__(self, dut, name, clock, reset, reset_active_level=False):
        self.target = BramPortTarget(dut, name, clock)
        self.slave = AxiLiteSlave(AxiLiteBus.from_prefix(dut, f"s_axi_{name}"), clock, reset,
                                  target=self.target, reset_active_level=reset_active_level)


class AsyncBus:
    """``read32``/``write32`` over a cocotbext-axi ``AxiLiteMaster`` (async)."""

    def __init__(self, master):
        self.master = master

    async def read32(self, addr):
        r = await self.master.read_dword(addr)
        return int(r)

    async def write32(self, addr, value, strb=0xF):
        if strb == 0xF:
            await self.master.write_dword(addr, value)
            return
        for i in range(4):
            if strb >> i & 1:
                await self.master.write(addr + i, bytes([(value >> (8 * i)) & 0xFF]))
