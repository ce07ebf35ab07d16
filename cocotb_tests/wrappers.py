# SPDX-License-Identifier: BSD-2-Clause
"""Test tops: flat AXI4-Stream names around internal ``amaranth.lib.stream``
interfaces, so that cocotbext-axi drives them (``s_axis_*``, ``m_axis_*``)."""

from amaranth import Module, Signal
from amaranth.lib import wiring
from amaranth.lib.wiring import In, Out

__all__ = ["AxisFFT"]


class AxisFFT(wiring.Component):
    """An FFT core with AXI4-Stream edges.

    ``tdata = {im, re}`` (``re`` in the low half), ``tuser[0]`` = inverse,
    ``tlast`` = last sample of a transform; ``first`` is regenerated as the
    beat after ``tlast`` (or the first beat after reset).
    """

    def __init__(self, core):
        self.core = core
        w = core.width
        super().__init__({
            "s_axis_tdata": In(2 * w), "s_axis_tuser": In(1), "s_axis_tlast": In(1),
            "s_axis_tvalid": In(1), "s_axis_tready": Out(1),
            "m_axis_tdata": Out(2 * w), "m_axis_tuser": Out(1), "m_axis_tlast": Out(1),
            "m_axis_tvalid": Out(1), "m_axis_tready": In(1),
            "overflow": Out(1), "framing_error": Out(1), "clear": In(1),
        })

    def elaborate(self, platform):
        m = Module()
        m.submodules.core = c = self.core
        w = c.width
        first = Signal(init=1)
        with m.If(self.s_axis_tvalid & self.s_axis_tready):
            m.d.sync += first.eq(self.s_axis_tlast)
        m.d.comb += [
            c.i.valid.eq(self.s_axis_tvalid),
            self.s_axis_tready.eq(c.i.ready),
            c.i.payload.re.eq(self.s_axis_tdata[:w]),
            c.i.payload.im.eq(self.s_axis_tdata[w:]),
            c.i.payload.inverse.eq(self.s_axis_tuser),
            c.i.payload.first.eq(first),
            c.i.payload.last.eq(self.s_axis_tlast),
            self.m_axis_tvalid.eq(c.o.valid),
            c.o.ready.eq(self.m_axis_tready),
            self.m_axis_tdata.eq(c.o.payload.re.as_unsigned() | (c.o.payload.im.as_unsigned() << w)),
            self.m_axis_tuser.eq(c.o.payload.inverse),
            self.m_axis_tlast.eq(c.o.payload.last),
            self.overflow.eq(c.overflow),
            self.framing_error.eq(c.framing_error),
            c.clear.eq(self.clear),
        ]
        return m
