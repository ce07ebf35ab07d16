# SPDX-License-Identifier: BSD-2-Clause
"""Sequential unsigned divider: one quotient bit per clock, saturating."""

from amaranth import Cat, Module, Mux, Signal
from amaranth.lib import wiring
from amaranth.lib.wiring import In, Out

__all__ = ["SeqDivider", "model"]


def model(n, d, q_width):
    """``min(n // d, 2**q_width - 1)``; ``d`` must be positive."""
    if d <= 0:
        raise ValueError(f"divisor {d} must be positive")
    return min(n // d, (1 << q_width) - 1)


class SeqDivider(wiring.Component):
    """Restoring division ``q = min(n // d, 2**q_width - 1)``.

    ``start`` samples ``n`` and ``d``; ``done`` pulses ``latency`` clocks
    later with ``q`` valid (held until the next start). The quotient saturates
    (``saturated`` high) when ``n >= d << q_width``; that check at the start
    guarantees the partial remainder stays below ``d``, so the loop needs
    exactly ``q_width`` steps whatever the operands. ``d = 0`` gives the
    saturated quotient (the caller flags it).

    Parameters
    ----------
    n_width, d_width, q_width : int
    """

    def __init__(self, n_width, d_width, q_width):
        for name, v in (("n_width", n_width), ("d_width", d_width), ("q_width", q_width)):
            if not isinstance(v, int) or not 1 <= v <= 160:
                raise ValueError(f"{name}={v!r} must be an int in 1..160")
        self._nw, self._dw, self._qw = n_width, d_width, q_width
        super().__init__({
            "start": In(1), "n": In(n_width), "d": In(d_width),
            "busy": Out(1), "done": Out(1), "q": Out(q_width), "saturated": Out(1),
        })

    @property
    def latency(self):
        """Clocks from ``start`` to ``done``."""
        return self._qw + 1

    def elaborate(self, platform):
        m = Module()
        dw, qw = self._dw, self._qw
        d = Signal(dw)
        rem = Signal(dw)           # partial remainder, < d once the check passed
        low = Signal(qw)           # dividend bits still to bring down, MSB first
        cnt = Signal(range(qw + 1))
        q = Signal(qw)
        sat = Signal()
        busy_d = Signal()
        with m.If(self.start):
            m.d.sync += [
                d.eq(self.d),
                low.eq(self.n),
                rem.eq(self.n >> qw),
                cnt.eq(qw),
                self.busy.eq(1),
                # n >= d << qw  <=>  (n >> qw) >= d: the quotient does not fit
                sat.eq((self.n >> qw) >= self.d),
            ]
        with m.Elif(self.busy):
            trial = Cat(low[qw - 1], rem)
            ge = trial >= d
            with m.If(ge):
                m.d.sync += rem.eq(trial - d)
            with m.Else():
                m.d.sync += rem.eq(trial)
            m.d.sync += [low.eq(low << 1), q.eq(Cat(ge, q[:-1])), cnt.eq(cnt - 1)]
            with m.If(cnt == 1):
                m.d.sync += self.busy.eq(0)
        m.d.sync += busy_d.eq(self.busy)
        m.d.comb += [
            self.done.eq(busy_d & ~self.busy),
            self.q.eq(Mux(sat, (1 << qw) - 1, q)),
            self.saturated.eq(sat),
        ]
        return m
