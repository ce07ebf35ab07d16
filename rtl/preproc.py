# SPDX-License-Identifier: BSD-2-Clause
"""Window preprocessing: log LUT, statistics, normalisation, Hanning window.

The arithmetic is :func:`rtl.preproc_model.preprocess` bit for bit. The
window arrives twice, in raster order, on ``i`` (the window reader replays it
from the big-window buffer):

* pass 1 (statistics): ``L = LUT[g]`` into ``S1 = sum L`` and
  ``S2 = sum L^2``; then ``V = N*S2 - S1^2`` (sequential multiplier),
  ``R = isqrt(V)`` (sequential square root), ``mean`` and
  ``inv = (N << inv_frac) // R`` (sequential divider; 0 for a flat window);
  ``i.ready`` is low meanwhile (``stats_cycles``);
* pass 2 (output): ``x = sat(round((L - mean) * hann * inv))`` onto ``o``,
  one sample per clock, in the FFT stream format (``im = 0``).

The Hanning ROM holds one quadrant; its address is the pixel's position in
the window, folded (``i`` or ``W-1-i``, which is the bitwise complement).
"""

from amaranth import Cat, Module, Mux, Signal, signed
from amaranth.lib import data, stream, wiring
from amaranth.lib.memory import Memory
from amaranth.lib.wiring import In, Out

from .arith import round_shift, saturate
from .fft.r22sdf import fft_layout
from .spec.params import FixedParams, ilog2
from .preproc_model import hann_quadrant, log_lut, preprocess
from .seqdiv import SeqDivider
from .seqmul import SeqMultiplier
from .seqsqrt import SeqIsqrt

__all__ = ["Preprocessor", "pixel_layout", "model"]

model = preprocess


def pixel_layout(params=None):
    """A window pixel as the reader replays it: ``params.grey_bits`` of grey
    (default :class:`FixedParams`) and the window's ``first``/``last``."""
    params = params or FixedParams()
    return data.StructLayout({"grey": params.grey_bits, "first": 1, "last": 1})


class Preprocessor(wiring.Component):
    """Two-pass window preprocessor.

    Parameters
    ----------
    params : FixedParams

    Attributes
    ----------
    i : In(stream.Signature(pixel_layout(params)))
    o : Out(stream.Signature(fft_layout(fft_width)))
    flat : Out(1)
        The last window was flat (``R < N``: all zeros out).
    overflow : Out(1)
        Pulses when an output sample saturated.
    """

    def __init__(self, params=None):
        params = params or FixedParams()
        if not isinstance(params, FixedParams):
            raise TypeError(f"params must be FixedParams, got {type(params).__name__}")
        self.params = p = params
        n = p.n_pixels
        self._n_bits = ilog2(n)
        self._lw = p.log_width
        self._s1w = self._lw + self._n_bits
        self._s2w = 2 * self._lw + self._n_bits
        self._vw = self._s2w + self._n_bits + 1
        self._rw = (self._vw + 1) // 2
        self._invw = p.inv_frac + 1
        self.mul = SeqMultiplier(self._s1w, self._s1w)
        self.sqrt = SeqIsqrt(self._vw)
        self.div = SeqDivider(self._n_bits + p.inv_frac + 1, self._rw, self._invw)
        super().__init__({
            "i": In(stream.Signature(pixel_layout(p))),
            "o": Out(stream.Signature(fft_layout(p.fft_width))),
            "flat": Out(1),
            "overflow": Out(1),
        })

    @property
    def stats_cycles(self):
        """Clocks between the last pixel of pass 1 and readiness for pass 2."""
        return 2 + self.mul.latency + 1 + self.sqrt.latency + 1 + self.div.latency + 1

    @property
    def latency(self):
        """Pipeline clocks from a pass-2 pixel to its output sample."""
        return 4

    def elaborate(self, platform):
        m = Module()
        p = self.params
        W, H = p.win_w, p.win_h
        n = p.n_pixels
        lw = self._lw
        m.submodules.mul = mul = self.mul
        m.submodules.sqrt = sqrt = self.sqrt
        m.submodules.div = div = self.div

        # one entry per grey value: 2**grey_bits, the same output width
        lut = Memory(shape=lw, depth=p.grey.lut_depth, init=[int(v) for v in log_lut(p)])
        hq = hann_quadrant(p)
        hann = Memory(shape=p.hann_bits, depth=(H // 2) * (W // 2),
                      init=[int(v) for v in hq.reshape(-1)])
        m.submodules.lut = lut
        m.submodules.hann = hann
        lut_rd = lut.read_port()
        hann_rd = hann.read_port()

        # which pass the sequencer (below) is in
        in_stats = Signal()
        in_out = Signal()
        s1 = Signal(self._s1w)
        s2 = Signal(self._s2w)
        mean = Signal(lw)
        v = Signal(self._vw)
        r = Signal(self._rw)
        inv = Signal(self._invw)

        # -- pipeline with one enable; stage 0 is the accepted pixel --------
        o = self.o
        en = Signal()
        m.d.comb += en.eq(~o.valid | o.ready)
        accept = Signal()
        stats_in = Signal()   # pass 1 has taken its last pixel; pass 2 waits
        m.d.comb += [
            self.i.ready.eq(en & ((in_stats & ~stats_in) | in_out)),
            accept.eq(self.i.valid & self.i.ready),
        ]
        with m.If(accept & self.i.payload.last & in_stats):
            m.d.sync += stats_in.eq(1)
        # pixel index within the window (raster), for the Hanning address
        idx = Signal(range(n))
        with m.If(accept):
            m.d.sync += idx.eq(Mux(self.i.payload.last, 0, idx + 1))
        lx = self._n_bits - ilog2(H)  # bits of the column index
        col = idx[:lx]
        row = idx[lx:]
        fcol = Mux(col[-1], ~col, col)[:lx - 1]
        frow = Mux(row[-1], ~row, row)[:ilog2(H) - 1]
        m.d.comb += [
            lut_rd.addr.eq(self.i.payload.grey), lut_rd.en.eq(en),
            hann_rd.addr.eq(Cat(fcol, frow)), hann_rd.en.eq(en),
        ]
        # stage 1: LUT and Hanning values (registered by the ROMs); every
        # stage carries its pixel's pass (statistics or output) with it, so
        # the passes can follow each other without a gap.
        v1 = Signal()
        out1 = Signal()
        f1 = Signal(2)
        with m.If(en):
            m.d.sync += [v1.eq(accept), out1.eq(in_out),
                         f1.eq(Cat(self.i.payload.first, self.i.payload.last))]
        L = lut_rd.data
        stat1 = v1 & ~out1
        with m.If(stat1 & en):
            m.d.sync += s1.eq(Mux(f1[0], L, s1 + L))
        # S2 lags S1 by one stage (the square is registered)
        sq = Signal(2 * lw)
        stat2 = Signal()
        f2s = Signal(2)
        with m.If(en):
            m.d.sync += [sq.eq(L * L), stat2.eq(stat1), f2s.eq(f1)]
        with m.If(stat2 & en):
            m.d.sync += s2.eq(Mux(f2s[0], sq, s2 + sq))

        # stage 2: t = (L - mean) * hann
        t = Signal(signed(lw + 1 + p.hann_bits))
        v2 = Signal()
        f2 = Signal(2)
        with m.If(en):
            m.d.sync += [t.eq((L - mean) * hann_rd.data),
                         v2.eq(v1 & out1), f2.eq(f1)]
        # stage 3: t * inv, exact
        prod = Signal(signed(len(t) + self._invw))
        v3 = Signal()
        f3 = Signal(2)
        with m.If(en):
            m.d.sync += [prod.eq(t * inv), v3.eq(v2), f3.eq(f2)]
        shift = p.hann_bits + p.inv_frac - p.fft_frac
        xv, xo = saturate(m, round_shift(prod, shift, p.pre_rounding), p.fft_width, name="x")
        # stage 4: output register
        with m.If(en):
            m.d.sync += [
                o.valid.eq(v3),
                o.payload.re.eq(xv),
                o.payload.im.eq(0),
                o.payload.inverse.eq(0),
                o.payload.first.eq(f3[0]),
                o.payload.last.eq(f3[1]),
            ]
        m.d.comb += self.overflow.eq(en & v3 & xo)

        # -- statistics arithmetic after pass 1 ---------------------------------
        go = Signal()
        with m.FSM() as fsm:
            with m.State("STATS"):
                # the last term reaches S2 at this edge: start on the next clock
                with m.If(stat2 & en & f2s[1]):
                    m.d.sync += go.eq(1)
                with m.If(go):
                    m.d.comb += [mul.start.eq(1), mul.a.eq(s1), mul.b.eq(s1)]
                    m.d.sync += [go.eq(0), stats_in.eq(0),
                                 mean.eq((s1 + (n // 2)) >> self._n_bits)]
                    m.next = "MUL"
            with m.State("MUL"):
                with m.If(mul.done):
                    m.d.sync += [v.eq((s2 << self._n_bits) - mul.p), go.eq(1)]
                    m.next = "SQRT"
            with m.State("SQRT"):
                with m.If(go):
                    m.d.comb += [sqrt.start.eq(1), sqrt.v.eq(v)]
                    m.d.sync += go.eq(0)
                with m.If(sqrt.done):
                    m.d.sync += [r.eq(sqrt.r), go.eq(1)]
                    m.next = "DIV"
            with m.State("DIV"):
                with m.If(go):
                    m.d.comb += [div.start.eq(1), div.n.eq(n << p.inv_frac), div.d.eq(r)]
                    m.d.sync += go.eq(0)
                with m.If(div.done):
                    flat = r < n
                    m.d.sync += [inv.eq(Mux(flat, 0, div.q)), self.flat.eq(flat)]
                    m.next = "OUT"
            with m.State("OUT"):
                with m.If(accept & self.i.payload.last):
                    m.next = "STATS"
        m.d.comb += [in_stats.eq(fsm.ongoing("STATS")), in_out.eq(fsm.ongoing("OUT"))]
        return m
