# SPDX-License-Identifier: BSD-2-Clause
"""Two-entry skid buffer: a registered stream stage with a registered ready.

``o`` is driven straight from flops, and ``i.ready`` is a flop too, so
neither handshake has a combinational path through this stage: the video
output of the front end can leave the chip and ``m_axis`` back-pressure
reaches ``s_axis_tready`` one clock later without a long path. Full
throughput (one transfer a clock) while ``o.ready`` is high.
"""

from amaranth import Module, Signal
from amaranth.lib import stream, wiring
from amaranth.lib.wiring import In, Out

__all__ = ["SkidBuffer"]


class SkidBuffer(wiring.Component):
    """Registered stream stage that never drops or duplicates a transfer.

    Parameters
    ----------
    shape : shape-castable
        Payload shape.

    Attributes
    ----------
    i : In(stream.Signature(shape))
        ``i.ready`` is registered (low only while the skid entry is full).
    o : Out(stream.Signature(shape))
        ``o.valid`` and ``o.payload`` are registered.
    """

    #: Clocks from an input transfer to the output when ``o.ready`` is high.
    LATENCY = 1

    def __init__(self, shape):
        self._shape = shape
        super().__init__({
            "i": In(stream.Signature(shape)),
            "o": Out(stream.Signature(shape)),
        })

    @property
    def latency(self):
        """Clocks from an input transfer to the output when ``o.ready`` is high."""
        return self.LATENCY

    def elaborate(self, platform):
        m = Module()
        spare_valid = Signal()
        spare = Signal(self._shape)
        m.d.comb += self.i.ready.eq(~spare_valid)
        with m.If(~self.o.valid | self.o.ready):
            # the output register is free after this clock: refill it, oldest first
            with m.If(spare_valid):
                m.d.sync += [self.o.payload.eq(spare), self.o.valid.eq(1), spare_valid.eq(0)]
            with m.Elif(self.i.valid):
                m.d.sync += [self.o.payload.eq(self.i.payload), self.o.valid.eq(1)]
            with m.Else():
                m.d.sync += self.o.valid.eq(0)
        with m.Elif(self.i.valid & self.i.ready):
            m.d.sync += [spare.eq(self.i.payload), spare_valid.eq(1)]
        return m
