# SPDX-License-Identifier: BSD-2-Clause
"""Correlation product ``P = F * Hc`` on the spectrum stream (the paper's
"Complex Mult" with H*), bit-exact with :func:`rtl.cmul_model.cmul_model`.

``F`` arrives in raster order; for each ``(u, v)`` the filter is read from
BRAM Hc at its half-plane entry (``u <= W/2``: ``(v, u)``; otherwise
``(-v mod H, W - u)``, conjugated). One 33 x 65-bit multiplier forms the
three products of the complex product's Gauss form on three consecutive
clocks::

    k1 = Hr * (Fr + Fi),   k2 = Fr * (Hi - Hr),   k3 = Fi * (Hr + Hi)
    Re = k1 - k3 = Fr*Hr - Fi*Hi,   Im = k1 + k2 = Fr*Hi + Fi*Hr

exact integers, so the sums before the rounding are those of the four-
product form. A sample enters every ``cycles_per_sample`` = 3 clocks: the
samples overlap in a five-stage pipeline, so 4096 samples cost about 12 k
clocks of the frame budget, on the DSPs of one multiplier.

The pipeline, one stage a clock after the input is taken (``s0``)::

    s0  F and Fr + Fi latched, Hc read (BRAM data one clock later)
    s1  k1 starts; Hi - Hr and Hr + Hi (Hi conjugated) latched
    s2  k2 starts;  acc_r = acc_i = k1
    s3  k3 starts;  acc_i += k2
    s4              acc_r -= k3
    s5  round, saturate, into the output buffer

The next sample may enter at the current one's ``s3``: ``F`` and the Hc
sums are read for the last time there, and the accumulators are read at
``s5`` before the next sample's ``s2`` writes them. Output back-pressure is
taken by a small buffer with credit: a sample enters only if it will find
room at its ``s5``.
"""

from amaranth import Cat, Module, Mux, Signal, signed
from amaranth.lib import fifo, stream, wiring
from amaranth.lib.wiring import In, Out

from .arith import round_shift, saturate
from .cmul_model import cmul_model
from .fft.r22sdf import fft_layout
from .spec.params import FixedParams, ilog2
from .unused import mark_unused

__all__ = ["CorrelationMultiplier", "model"]

model = cmul_model

#: Pipeline stages from the input's clock to the output buffer's write.
STAGES = 5
#: Entries of the output buffer: enough for the samples in flight at full rate.
OUT_DEPTH = 3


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
        if params is not None and not isinstance(params, FixedParams):
            raise TypeError(f"params must be FixedParams, got {type(params).__name__}")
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
        """Clocks between two samples when input and output never wait."""
        return 3

    @property
    def latency(self):
        """Clocks from a sample's input transfer to its output being valid."""
        return STAGES + 1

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

        # s[j]: a sample is at stage j (s[0] is the input transfer itself)
        s = [Signal(name=f"s{j}") for j in range(STAGES + 1)]
        m.d.sync += [s[j + 1].eq(s[j]) for j in range(STAGES)]

        # output buffer; a sample enters only with room for it and those in flight
        m.submodules.obuf = ob = fifo.SyncFIFO(width=2 * fw + 2, depth=OUT_DEPTH)
        inflight = sum(s[1:], start=ob.level)
        m.d.comb += [
            self.i.ready.eq(~(s[1] | s[2]) & (inflight < OUT_DEPTH)),
            s[0].eq(self.i.valid & self.i.ready),
        ]
        # the input is always a forward spectrum; the output's flag is set to inverse
        mark_unused(m, "i_inverse", self.i.payload.inverse)

        fr = Signal(signed(fw))
        fi = Signal(signed(fw))
        fs = Signal(signed(fw + 1))
        tags_in = Signal(2)
        tags_out = Signal(2)
        conj_r = Signal()
        with m.If(s[0]):
            m.d.comb += self.h_en.eq(1)
            re, im = self.i.payload.re, self.i.payload.im
            m.d.sync += [fr.eq(re), fi.eq(im), fs.eq(re + im), conj_r.eq(conj),
                         tags_in.eq(Cat(self.i.payload.first, self.i.payload.last))]
            # raster position of the next sample
            with m.If(self.i.payload.last):
                m.d.sync += [u.eq(0), v.eq(0)]
            with m.Elif(u == W - 1):
                m.d.sync += [u.eq(0), v.eq(v + 1)]
            with m.Else():
                m.d.sync += u.eq(u + 1)

        hd = Signal(signed(hw + 1))   # Hi - Hr
        hs = Signal(signed(hw + 1))   # Hr + Hi
        ma = Signal(signed(fw + 1))
        mb = Signal(signed(hw + 1))
        prod = Signal(signed(fw + hw + 2))
        acc_r = Signal(signed(fw + hw + 3))
        acc_i = Signal(signed(fw + hw + 3))
        m.d.sync += prod.eq(ma * mb)
        with m.If(s[1]):      # Hc arrives
            him = Mux(conj_r, -self.h_im, self.h_im)
            m.d.sync += [hd.eq(him - self.h_re), hs.eq(self.h_re + him)]
            m.d.comb += [ma.eq(fs), mb.eq(self.h_re)]
        with m.If(s[2]):
            m.d.comb += [ma.eq(fr), mb.eq(hd)]
            m.d.sync += [acc_r.eq(prod), acc_i.eq(prod)]
        with m.If(s[3]):
            # the last read of F, of the Hc sums and of the tags: the next
            # sample may enter now
            m.d.comb += [ma.eq(fi), mb.eq(hs)]
            m.d.sync += [acc_i.eq(acc_i + prod), tags_out.eq(tags_in)]
        with m.If(s[4]):
            m.d.sync += acc_r.eq(acc_r - prod)

        sh = p.cmul_shift
        pr, o1 = saturate(m, round_shift(acc_r, sh, p.cmul_rounding), fw, name="pr")
        pi, o2 = saturate(m, round_shift(acc_i, sh, p.cmul_rounding), fw, name="pi")
        m.d.comb += [
            ob.w_en.eq(s[5]),
            ob.w_data.eq(Cat(pr, pi, tags_out)),
            self.overflow.eq(s[5] & (o1 | o2)),
            self.o.valid.eq(ob.r_rdy),
            ob.r_en.eq(self.o.ready),
            self.o.payload.re.eq(ob.r_data[:fw]),
            self.o.payload.im.eq(ob.r_data[fw:2 * fw]),
            self.o.payload.first.eq(ob.r_data[2 * fw]),
            self.o.payload.last.eq(ob.r_data[2 * fw + 1]),
            self.o.payload.inverse.eq(1),
        ]
        return m
