# SPDX-License-Identifier: BSD-2-Clause
"""The PS driver's sequences (:mod:`sw_ps.driver`) over AXI on the emitted RTL.

:class:`CocotbRunner` is the async counterpart of
:class:`sw_ps.model_io.ModelRunner`: register ops go through a cocotbext-axi
``AxiLiteMaster`` on ``s_axi_ctrl_*``, BRAM ops through two more masters
into the emulated AXI BRAM Controllers (:mod:`sim.cosim.bram_ctrl`) onto the
design's ``bram_patch_*`` / ``bram_coef_*`` ports, and a wait for the
interrupt is the bench's own (it stops the PS clock while video streams).
"""

import logging

from cocotbext.axi import AxiLiteBus, AxiLiteMaster

from sim.cosim.bram_ctrl import AsyncBus, AxiBramController
from sw_ps import regs
from sw_ps.ops import PORTS, BramRead, BramWrite, RegRead, RegWrite, WaitIrq

__all__ = ["CocotbRunner"]


class CocotbRunner:
    """Carries out driver sequences on the RTL, in cocotb.

    Parameters
    ----------
    dut : cocotb handle
        The bench with ``s_axi_ctrl_*``, ``s_axi_<port>_*`` and ``bram_<port>_*``.
    clock, resetn
        Clock and active-low reset of the AXI objects.
    wait_irq : async callable
        ``await wait_irq(limit_clocks)``: returns once the interrupt line is
        high, fails after ``limit_clocks`` clocks.
    frame_clocks : int
        Clocks of a frame period of the video (turns a :class:`WaitIrq`'s
        ``frames`` into clocks).
    """

    def __init__(self, dut, clock, resetn, wait_irq, frame_clocks):
        if not isinstance(frame_clocks, int) or frame_clocks <= 0:
            raise ValueError(f"frame_clocks={frame_clocks!r} must be a positive int")

        def master(prefix):
            return AxiLiteMaster(AxiLiteBus.from_prefix(dut, prefix), clock, resetn,
                                 reset_active_level=False)

        self.ctrl = AsyncBus(master("s_axi_ctrl"))
        self.brams = {p: AsyncBus(master(f"s_axi_{p}")) for p in PORTS}
        self.controllers = {p: AxiBramController(dut, p, clock, resetn) for p in PORTS}
        self.wait_irq = wait_irq
        self.frame_clocks = frame_clocks
        # cocotbext-axi logs every beat at INFO: thousands of lines a patch
        objs = [self.ctrl.master] + [b.master for b in self.brams.values()] + \
            [c.slave for c in self.controllers.values()]
        for obj in objs:
            for part in ("write_if", "read_if"):
                sub = getattr(obj, part, None)
                if sub is not None:
                    sub.log.setLevel(logging.WARNING)

    async def do(self, op):
        """Carry out one op; returns what the sequence receives."""
        if isinstance(op, RegRead):
            return regs.unpack(op.name, await self.ctrl.read32(regs.offset(op.name)))
        if isinstance(op, RegWrite):
            await self.ctrl.write32(regs.offset(op.name), op.word)
            return None
        if isinstance(op, BramRead):
            return await self.brams[op.port].read32(op.addr)
        if isinstance(op, BramWrite):
            await self.brams[op.port].write32(op.addr, op.word, op.strb)
            return None
        if isinstance(op, WaitIrq):
            await self.wait_irq(op.frames * self.frame_clocks)
            return None
        raise TypeError(f"a driver sequence yielded {op!r}, not a driver op")

    async def run(self, seq, before_wait=None):
        """Run sequence ``seq`` to its end; returns its value.

        ``before_wait(op)`` is called at every :class:`WaitIrq` before the
        wait: where the bench hands the PL the frame it is to act on.
        """
        value = None
        try:
            while True:
                op = seq.send(value)
                if isinstance(op, WaitIrq) and before_wait is not None:
                    before_wait(op)
                value = await self.do(op)
        except StopIteration as stop:
            return stop.value
