# SPDX-License-Identifier: BSD-2-Clause
"""Sequential multiplier: one multiplier bit per clock (shift and add)."""

from amaranth import Module, Mux, Signal, unsigned
from amaranth import signed as _signed
from amaranth.lib import wiring
from amaranth.lib.wiring import In, Out

__all__ = ["SeqMultiplier", "model"]


def model(a, b):
    return int(a) * int(b)


class SeqMultiplier(wiring.Component):
    """``p = a * b``, exact, over ``b_width`` clocks.

    For once-a-frame products (the statistics behind the normalisation and
    the PSR) this costs an adder instead of a tree of DSPs.

    Parameters
    ----------
    a_width, b_width : int
    signed : bool
        Both operands two's complement (``b``'s sign bit weighs
        ``-2**(b_width-1)``).
    """

    def __init__(self, a_width, b_width, *, signed=False):
        for name, v in (("a_width", a_width), ("b_width", b_width)):
            if not isinstance(v, int) or not 1 <= v <= 128:
                raise ValueError(f"{name}={v!r} must be an int in 1..128")
        self._aw, self._bw, self._signed = a_width, b_width, bool(signed)
        sh = _signed if signed else unsigned
        pw = a_width + b_width
        super().__init__({"start": In(1), "a": In(sh(a_width)), "b": In(sh(b_width)),
                          "busy": Out(1), "done": Out(1), "p": Out(sh(pw))})

    @property
    def latency(self):
        return self._bw + 1

    def elaborate(self, platform):
        m = Module()
        aw, bw = self._aw, self._bw
        pw = aw + bw
        sg = self._signed
        acc = Signal(_signed(pw + 1) if sg else unsigned(pw))
        a = Signal(_signed(pw + 1) if sg else unsigned(pw))   # a, shifted left each step
        b = Signal(bw)
        cnt = Signal(range(bw + 1))
        busy_d = Signal()
        with m.If(self.start):
            m.d.sync += [acc.eq(0), a.eq(self.a), b.eq(self.b), cnt.eq(bw), self.busy.eq(1)]
        with m.Elif(self.busy):
            last = cnt == 1
            # the sign bit of a signed b has negative weight
            term = Mux(b[0], Mux(last & sg, -a, a), 0) if sg else Mux(b[0], a, 0)
            m.d.sync += [acc.eq(acc + term), a.eq(a << 1), b.eq(b >> 1), cnt.eq(cnt - 1)]
            with m.If(last):
                m.d.sync += self.busy.eq(0)
        m.d.sync += busy_d.eq(self.busy)
        m.d.comb += [self.done.eq(busy_d & ~self.busy), self.p.eq(acc)]
        return m
