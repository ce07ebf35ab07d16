# SPDX-License-Identifier: BSD-2-Clause
"""Sequential integer square root: one result bit per clock."""

import math

from amaranth import Cat, Module, Signal
from amaranth.lib import wiring
from amaranth.lib.wiring import In, Out

__all__ = ["SeqIsqrt", "model"]


def model(v):
    return math.isqrt(int(v))


class SeqIsqrt(wiring.Component):
    """``r = floor(sqrt(v))`` by the digit-by-digit (restoring) method.

    ``start`` samples ``v``; ``done`` pulses ``latency`` clocks later with
    ``r`` valid and held until the next start.

    Parameters
    ----------
    width : int
        Width of ``v``; ``r`` has ``ceil(width / 2)`` bits.
    """

    def __init__(self, width):
        if not isinstance(width, int) or not 2 <= width <= 192:
            raise ValueError(f"width={width!r} must be an int in 2..192")
        self._w = width + (width & 1)
        super().__init__({"start": In(1), "v": In(width), "busy": Out(1), "done": Out(1),
                          "r": Out(self._w // 2)})

    @property
    def latency(self):
        return self._w // 2 + 1

    def elaborate(self, platform):
        m = Module()
        w = self._w
        h = w // 2
        x = Signal(w)            # remaining radicand bits, two at a time from the top
        rem = Signal(h + 2)      # partial remainder
        root = Signal(h)
        cnt = Signal(range(h + 1))
        busy_d = Signal()
        with m.If(self.start):
            m.d.sync += [x.eq(self.v), rem.eq(0), root.eq(0), cnt.eq(h), self.busy.eq(1)]
        with m.Elif(self.busy):
            trial_rem = Cat(x[w - 2:], rem)          # rem * 4 + next two bits
            trial_sub = Cat(1, 0, root)              # (root * 4) + 1
            ge = trial_rem >= trial_sub
            with m.If(ge):
                m.d.sync += rem.eq(trial_rem - trial_sub)
            with m.Else():
                m.d.sync += rem.eq(trial_rem)
            m.d.sync += [x.eq(x << 2), root.eq(Cat(ge, root[:-1])), cnt.eq(cnt - 1)]
            with m.If(cnt == 1):
                m.d.sync += self.busy.eq(0)
        m.d.sync += busy_d.eq(self.busy)
        m.d.comb += [self.done.eq(busy_d & ~self.busy), self.r.eq(root)]
        return m
