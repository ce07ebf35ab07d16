# SPDX-License-Identifier: BSD-2-Clause
"""Correlation product ``P = F * Hc`` on the spectrum stream (the paper's
"Complex Mult" with H*), bit-exact with :func:`rtl.cmul_model.cmul_model`.

``F`` arrives in raster order; for each ``(u, v)`` the filter is read from
BRAM Hc at its half-plane entry (``u <= W/2``: ``(v, u)``; otherwise
``(-v mod H, W - u)``, conjugated). One 32 x 64-bit multiplier forms the four
partial products in turn (an accumulator subtracts or adds them), so a
sample takes ``cycles_per_sample`` clocks: 4096 samples cost about 25 k
clocks of the frame budget and 8 DSPs instead of 32.
"""

from amaranth import Cat, Module, Mux, Signal, signed
from amaranth.lib import stream, wiring
from amaranth.lib.wiring import In, Out

from .arith import round_shift, saturate
from .cmul_model import cmul_model
from .fft.r22sdf import fft_layout
from .spec.params import FixedParams, ilog2
from .unused import mark_unused

__all__ = ["CorrelationMultiplier", "model"]

model = cmul_model


class CorrelationMultiplier(wiring.Component):
    """Streaming ``F * Hc``.

    Parameters
    ----------
    params : FixedParams

    Attributes
    ----------
    i, o : FFT streams (``o`` has ``inverse = 1``: it feeds the IFFT)
    h_addr, h_en : Out -- read port of BRAM Hc (data one clock later)
    h_re, h_im : In(h_width)
    overflow : Out(1), pulses when a product saturated
    """

    def __init__(self, params=None):
        self.params = p = params or FixedParams()
        super().__init__({
            "i": In(stream.Signature(fft_layout(p.fft_width))),
            "o": Out(stream.Signature(fft_layout(p.fft_width))),
            "h_addr": Out(range(p.n_coef)),
            "h_en": Out(1),
            "h_re": In(signed(p.h_width)),
            "h_im": In(signed(p.h_width)),
            "overflow": Out(1),
        })

    @property
    def cycles_per_sample(self):
        """Clocks a sample occupies the unit when the output never stalls."""
        return 7

    def elaborate(self, platform):
        m = Module()
        p = self.params
        W, H = p.win_w, p.win_h
        lw, lh = ilog2(W), ilog2(H)
        fw, hw = p.fft_width, p.h_width
        u = Signal(lw)
        v = Signal(lh)
        conj = u > W // 2
        uh = Mux(conj, W - u, u)
        vh = Mux(conj, (H - v)[:lh], v)
        # k = vh * (W/2 + 1) + uh
        m.d.comb += self.h_addr.eq((vh << (lw - 1)) + vh + uh)

        fr = Signal(signed(fw))
        fi = Signal(signed(fw))
        tags = Signal(2)
        hr = Signal(signed(hw))
        hi = Signal(signed(hw))
        ma = Signal(signed(fw))
        mb = Signal(signed(hw))
        prod = Signal(signed(fw + hw))
        acc_r = Signal(signed(fw + hw + 1))
        acc_i = Signal(signed(fw + hw + 1))
        m.d.sync += prod.eq(ma * mb)
        step = Signal(range(8))
        conj_r = Signal()
        s = p.cmul_shift
        pr, o1 = saturate(m, round_shift(acc_r, s, p.cmul_rounding), fw, name="pr")
        pi, o2 = saturate(m, round_shift(acc_i, s, p.cmul_rounding), fw, name="pi")

        with m.If(self.o.valid & self.o.ready):
            m.d.sync += self.o.valid.eq(0)

        m.d.comb += self.i.ready.eq((step == 0) & (~self.o.valid | self.o.ready))
        # the input is always a forward spectrum; the output's flag is set to inverse
        mark_unused(m, "i_inverse", self.i.payload.inverse)
        with m.Switch(step):
            with m.Case(0):
                with m.If(self.i.valid & self.i.ready):
                    m.d.comb += self.h_en.eq(1)
                    m.d.sync += [fr.eq(self.i.payload.re), fi.eq(self.i.payload.im),
                                 tags.eq(Cat(self.i.payload.first, self.i.payload.last)),
                                 step.eq(1)]
                    # raster position of the next sample
                    with m.If(self.i.payload.last):
                        m.d.sync += [u.eq(0), v.eq(0)]
                    with m.Elif(u == W - 1):
                        m.d.sync += [u.eq(0), v.eq(v + 1)]
                    with m.Else():
                        m.d.sync += u.eq(u + 1)
                    m.d.sync += conj_r.eq(conj)
            with m.Case(1):  # Hc arrives; products Fr*Hr
                him = Mux(conj_r, -self.h_im, self.h_im)
                m.d.sync += [hr.eq(self.h_re), hi.eq(him), step.eq(2)]
                m.d.comb += [ma.eq(fr), mb.eq(self.h_re)]
            with m.Case(2):  # Fi*Hi; acc_r = Fr*Hr
                m.d.comb += [ma.eq(fi), mb.eq(hi)]
                m.d.sync += [acc_r.eq(prod), step.eq(3)]
            with m.Case(3):  # Fr*Hi; acc_r -= Fi*Hi
                m.d.comb += [ma.eq(fr), mb.eq(hi)]
                m.d.sync += [acc_r.eq(acc_r - prod), step.eq(4)]
            with m.Case(4):  # Fi*Hr; acc_i = Fr*Hi
                m.d.comb += [ma.eq(fi), mb.eq(hr)]
                m.d.sync += [acc_i.eq(prod), step.eq(5)]
            with m.Case(5):  # acc_i += Fi*Hr
                m.d.sync += [acc_i.eq(acc_i + prod), step.eq(6)]
            with m.Case(6):  # round, saturate, present once the output register is free
                with m.If(~self.o.valid | self.o.ready):
                    m.d.sync += [
                        self.o.valid.eq(1),
                        self.o.payload.re.eq(pr),
                        self.o.payload.im.eq(pi),
                        self.o.payload.inverse.eq(1),
                        self.o.payload.first.eq(tags[0]),
                        self.o.payload.last.eq(tags[1]),
                        step.eq(0),
                    ]
                    m.d.comb += self.overflow.eq(o1 | o2)
        return m
