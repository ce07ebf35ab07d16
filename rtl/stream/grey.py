# SPDX-License-Identifier: BSD-2-Clause
"""RGB to grey for several pixels a clock, bit-exact to :mod:`rtl.stream.grey_model`.

``grey = min(gmax, (wr*R + wg*G + wb*B + half) >> (16 - grey_bits))``
(``rtl.spec.params.grey_format``: ``min(255, (... + 128) >> 8)`` for 8-bit
grey, ``min(1023, (... + 32) >> 6)`` for 10-bit). Two pipeline stages,
both advancing only when ``en`` is high so that the converter can sit inside
a stalling pipeline: the products are registered (two lanes' products of a
weight in one DSP48E2 with its output register), then the sum, rounding and
saturation.
"""

from amaranth import Cat, Const, Module, Mux, Signal
from amaranth.lib import wiring
from amaranth.lib.wiring import In, Out

from ..spec.params import CHANNEL_BITS, GREY_WEIGHT_BITS, FixedParams, grey_format

__all__ = ["GreyLanes"]


class GreyLanes(wiring.Component):
    """Grey conversion of ``lanes`` pixels in the Xilinx video pixel format.

    Parameters
    ----------
    lanes : int
        Pixels per word, 1..8.
    grey_bits : int
        Grey width, 8 or 10 (``FixedParams.grey_bits``).

    Attributes
    ----------
    en : In(1)
        Clock enable of both stages.
    rgb : In(24 * lanes)
        Pixel ``p`` in bits ``[24p+23:24p]``: G in ``[7:0]``, B in ``[15:8]``,
        R in ``[23:16]`` (UG934).
    wr, wg, wb : In(8)
        Weights in 1/256; sampled with the pixels in the first stage.
    grey : Out(grey_bits * lanes)
        Grey of pixel ``p`` in bits ``[grey_bits*(p+1)-1:grey_bits*p]``,
        ``latency`` enabled clocks after its pixel.
    """

    def __init__(self, lanes=4, grey_bits=FixedParams.grey_bits):
        if not isinstance(lanes, int) or isinstance(lanes, bool) or not 1 <= lanes <= 8:
            raise ValueError(f"lanes={lanes!r} must be an int in 1..8")
        self._lanes = lanes
        self._fmt = g = grey_format(grey_bits)
        super().__init__({
            "en": In(1),
            "rgb": In(24 * lanes),
            "wr": In(GREY_WEIGHT_BITS), "wg": In(GREY_WEIGHT_BITS), "wb": In(GREY_WEIGHT_BITS),
            "grey": Out(g.bits * lanes),
        })

    @property
    def lanes(self):
        return self._lanes

    @property
    def grey_bits(self):
        return self._fmt.bits

    @property
    def latency(self):
        """Enabled clocks from ``rgb`` to ``grey``."""
        return 2

    def elaborate(self, platform):
        m = Module()
        fmt = self._fmt
        # a product of a channel and a weight; the grey's LSB is 2**shift of it
        pw = CHANNEL_BITS + GREY_WEIGHT_BITS
        chans = []
        for p in range(self._lanes):
            px = self.rgb[24 * p:24 * p + 24]
            chans.append({"g": px[0:8], "b": px[8:16], "r": px[16:24]})
        # Two lanes share one multiplier a weight: (c0 + c1 * 2**pw) * w holds
        # c0 * w in its low pw bits and c1 * w above them (c0 * w < 2**pw:
        # no carry crosses), one DSP48E2 (24 x 8 bits) for two products.
        prods = [[None] * 3 for _ in range(self._lanes)]
        for p0 in range(0, self._lanes, 2):
            pair = p0 + 1 < self._lanes
            for c, (name, wt) in enumerate((("r", self.wr), ("g", self.wg), ("b", self.wb))):
                a = Cat(chans[p0][name], Const(0, pw - CHANNEL_BITS), chans[p0 + 1][name]) \
                    if pair else chans[p0][name]
                pr = Signal(2 * pw if pair else pw, name=f"p{p0}_{name}")
                with m.If(self.en):
                    m.d.sync += pr.eq(a * wt)
                prods[p0][c] = pr[:pw]
                if pair:
                    prods[p0 + 1][c] = pr[pw:]
        outs = []
        for p in range(self._lanes):
            # 3 * 255 * 255 + half < 2**18: two bits above a product
            s = Signal(pw + 2, name=f"sum{p}")
            m.d.comb += s.eq(prods[p][0] + prods[p][1] + prods[p][2] + fmt.half)
            y = Signal(fmt.bits, name=f"grey{p}")
            # above 2**pw the shifted sum exceeds the grey maximum: saturate
            with m.If(self.en):
                m.d.sync += y.eq(Mux(s[pw:].any(), fmt.max, s[fmt.shift:pw]))
            outs.append(y)
        m.d.comb += self.grey.eq(Cat(*outs))
        return m
