# SPDX-License-Identifier: BSD-2-Clause
"""Peak search and peak-to-sidelobe ratio of the response, bit-exact with
:mod:`rtl.peak_model`.

While the response streams out of the 2-D IFFT (raster order) the unit keeps
the first maximum (a later sample replaces it only when strictly larger:
the model's tie rule), ``S1 = sum r`` and ``S2 = sum r^2``. It then reads the
``e x e`` square around the peak back from the IFFT's working RAM (the
auxiliary port; wrapped addresses) for ``E1``, ``E2``, and computes, with one
sequential multiplier, square root and divider::

    T1 = S1 - E1, T2 = S2 - E2, num = n*peak - T1, D = n*T2 - T1^2
    PSR = min((num << psr_frac) // isqrt(D), 2^psr_width - 1), 0 if num <= 0

The whole PSR costs about ``4096 + 121 + 400`` clocks, off the critical
stream (the peak search runs on it).
"""

from amaranth import Cat, Module, Mux, Signal, signed
from amaranth.lib import stream, wiring
from amaranth.lib.wiring import In, Out

from .fft.r22sdf import fft_layout
from .spec.params import FixedParams, ilog2
from .unused import mark_unused
from .peak_model import peak_model, psr_model
from .seqdiv import SeqDivider
from .seqmul import SeqMultiplier
from .seqsqrt import SeqIsqrt

__all__ = ["PeakPsr", "model"]


def model(r, params):
    """``(py, px, peak, psr)`` of a response map."""
    py, px, peak = peak_model(r)
    psr, _ = psr_model(r, py, px, params)
    return py, px, peak, psr


class PeakPsr(wiring.Component):
    """Peak, displacement and PSR of one response map.

    Parameters
    ----------
    params : FixedParams
    """

    def __init__(self, params=None):
        self.params = p = params or FixedParams()
        n = p.n_pixels
        fw = p.fft_width
        nb = ilog2(n)
        self._s1w = fw + nb + 1          # signed sum of n values
        self._s2w = 2 * fw + nb          # unsigned sum of squares
        self.mul = SeqMultiplier(self._s1w + 1, self._s2w + 1, signed=True)
        self._dw = self._s1w + self._s2w + 2
        self.sqrt = SeqIsqrt(self._dw)
        self.div = SeqDivider(self._s1w + nb + 2 + p.psr_frac, (self._dw + 1) // 2, p.psr_width)
        lw, lh = ilog2(p.win_w), ilog2(p.win_h)
        super().__init__({
            "i": In(stream.Signature(fft_layout(fw))),
            "aux_addr": Out(range(n)), "aux_en": Out(1), "aux_data": In(2 * fw),
            "busy": Out(1), "done": Out(1),
            "peak": Out(signed(fw)), "px": Out(lw), "py": Out(lh),
            "dx": Out(signed(lw + 1)), "dy": Out(signed(lh + 1)),
            "psr": Out(p.psr_width),
        })

    def elaborate(self, platform):
        m = Module()
        p = self.params
        W, H = p.win_w, p.win_h
        lw, lh = ilog2(W), ilog2(H)
        fw = p.fft_width
        n = p.n_pixels
        e = p.psr_exclude
        half = e // 2
        n_side = n - e * e
        m.submodules.mul = mul = self.mul
        m.submodules.sqrt = sqrt = self.sqrt
        m.submodules.div = div = self.div

        # -- streaming pass -----------------------------------------------------
        k = Signal(range(n))
        best = Signal(signed(fw))
        best_k = Signal(range(n))
        s1 = Signal(signed(self._s1w))
        s2 = Signal(self._s2w)
        r = self.i.payload.re
        # the response of a real correlation: its imaginary part is rounding only
        mark_unused(m, "i_im", self.i.payload.im, self.i.payload.inverse)
        sq = Signal(2 * fw)
        sq_v = Signal()
        sq_first = Signal()
        sq_last = Signal()
        m.d.sync += [sq.eq(r * r), sq_v.eq(0)]
        streaming = Signal()   # the sequencer is in STREAM: the response may flow
        m.d.comb += self.i.ready.eq(streaming)
        with m.If(self.i.valid & self.i.ready):
            first = self.i.payload.first
            m.d.sync += [sq_v.eq(1), sq_first.eq(first), sq_last.eq(self.i.payload.last),
                         k.eq(Mux(self.i.payload.last, 0, k + 1))]
            with m.If(first):
                m.d.sync += [best.eq(r), best_k.eq(0), s1.eq(r)]
            with m.Else():
                m.d.sync += s1.eq(s1 + r)
                with m.If(r > best):
                    m.d.sync += [best.eq(r), best_k.eq(k)]
        with m.If(sq_v):
            m.d.sync += s2.eq(Mux(sq_first, sq, s2 + sq))

        # -- exclusion square: 121 reads through the auxiliary port ------------
        ex_i = Signal(range(e + 1))
        ex_j = Signal(range(e + 1))
        ex_issue = Signal()
        rd_v = Signal()
        rd_last = Signal()
        e1 = Signal(signed(self._s1w))
        e2 = Signal(self._s2w)
        exsq = Signal(2 * fw)
        exsq_v = Signal()
        exsq_last = Signal()
        bx = best_k[:lw]
        by = best_k[lw:]
        col = (bx + ex_i - half)[:lw]     # wraps modulo W
        row = (by + ex_j - half)[:lh]
        m.d.comb += [self.aux_addr.eq(Cat(col, row)), self.aux_en.eq(ex_issue)]
        rv = self.aux_data[:fw].as_signed()
        m.d.sync += [rd_v.eq(ex_issue), rd_last.eq(ex_issue & (ex_i == e - 1) & (ex_j == e - 1)),
                     exsq.eq(rv * rv), exsq_v.eq(rd_v), exsq_last.eq(rd_last)]
        with m.If(rd_v):
            m.d.sync += e1.eq(e1 + rv)
        with m.If(exsq_v):
            m.d.sync += e2.eq(e2 + exsq)

        t1 = Signal(signed(self._s1w + 1))
        t2 = Signal(self._s2w)
        num = Signal(signed(self._s1w + ilog2(n) + 2))
        prod2 = Signal(signed(len(mul.p)))
        dval = Signal(self._dw)
        go = Signal()
        m.d.sync += self.done.eq(0)   # a pulse, with the results it announces
        with m.FSM() as fsm:
            with m.State("STREAM"):
                with m.If(sq_v & sq_last):
                    m.d.sync += [ex_i.eq(0), ex_j.eq(0), e1.eq(0), e2.eq(0)]
                    m.next = "EXCLUDE"
            with m.State("EXCLUDE"):
                with m.If(~((ex_j == e) & (ex_i == 0))):
                    m.d.comb += ex_issue.eq(1)
                    with m.If(ex_i == e - 1):
                        m.d.sync += [ex_i.eq(0), ex_j.eq(ex_j + 1)]
                    with m.Else():
                        m.d.sync += ex_i.eq(ex_i + 1)
                with m.If(exsq_v & exsq_last):
                    m.d.sync += go.eq(1)
                    m.next = "MUL_PEAK"
            with m.State("MUL_PEAK"):   # n * peak
                with m.If(go):
                    m.d.comb += [mul.start.eq(1), mul.a.eq(n_side), mul.b.eq(best)]
                    m.d.sync += [go.eq(0), t1.eq(s1 - e1), t2.eq(s2 - e2)]
                with m.If(mul.done):
                    m.d.sync += [num.eq(mul.p - t1), go.eq(1)]
                    m.next = "MUL_T2"
            with m.State("MUL_T2"):     # n * T2
                with m.If(go):
                    m.d.comb += [mul.start.eq(1), mul.a.eq(n_side), mul.b.eq(t2)]
                    m.d.sync += go.eq(0)
                with m.If(mul.done):
                    m.d.sync += [prod2.eq(mul.p), go.eq(1)]
                    m.next = "MUL_T1_T1"
            with m.State("MUL_T1_T1"):  # T1 * T1
                with m.If(go):
                    m.d.comb += [mul.start.eq(1), mul.a.eq(t1), mul.b.eq(t1)]
                    m.d.sync += go.eq(0)
                with m.If(mul.done):
                    m.d.sync += [dval.eq(prod2 - mul.p), go.eq(1)]
                    m.next = "SQRT"
            with m.State("SQRT"):
                with m.If(go):
                    m.d.comb += [sqrt.start.eq(1), sqrt.v.eq(dval)]
                    m.d.sync += go.eq(0)
                with m.If(sqrt.done):
                    m.d.sync += go.eq(1)
                    m.next = "DIV"
            with m.State("DIV"):
                with m.If(go):
                    m.d.comb += [div.start.eq(1), div.n.eq(num << p.psr_frac), div.d.eq(sqrt.r)]
                    m.d.sync += go.eq(0)
                with m.If(div.done):
                    m.next = "FINISH"
            with m.State("FINISH"):
                top = (1 << p.psr_width) - 1
                m.d.sync += [
                    self.psr.eq(Mux(num <= 0, 0, Mux(dval == 0, top, div.q))),
                    self.peak.eq(best),
                    self.px.eq(bx), self.py.eq(by),
                    self.dx.eq(Mux(bx >= W // 2, bx - W, bx)),
                    self.dy.eq(Mux(by >= H // 2, by - H, by)),
                    self.done.eq(1),
                ]
                m.next = "STREAM"
        m.d.comb += [streaming.eq(fsm.ongoing("STREAM")), self.busy.eq(~streaming)]
        return m
