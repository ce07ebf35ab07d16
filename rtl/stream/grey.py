# SPDX-License-Identifier: BSD-2-Clause
"""RGB to grey for several pixels a clock, bit-exact to :mod:`rtl.stream.grey_model`.

``grey = min(gmax, (wr*R + wg*G + wb*B + half) >> (16 - grey_bits))``
(``rtl.spec.params.grey_format``: ``min(255, (... + 128) >> 8)`` for 8-bit
grey, ``min(1023, (... + 32) >> 6)`` for 10-bit). Two pipeline stages,
both advancing only when ``en`` is high so that the converter can sit inside
a stalling pipeline: the products are registered (a DSP48E2 or LUT multiplier
with its output register), then the sum, rounding and saturation.
"""

from amaranth import Cat, Module, Mux, Signal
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
        outs = []
        for p in range(self._lanes):
            px = self.rgb[24 * p:24 * p + 24]
            g, b, r = px[0:8], px[8:16], px[16:24]
            prods = []
            for name, ch, wt in (("r", r, self.wr), ("g", g, self.wg), ("b", b, self.wb)):
                pr = Signal(pw, name=f"p{p}_{name}")
                with m.If(self.en):
                    m.d.sync += pr.eq(ch * wt)
                prods.append(pr)
            # 3 * 255 * 255 + half < 2**18: two bits above a product
            s = Signal(pw + 2, name=f"sum{p}")
            m.d.comb += s.eq(prods[0] + prods[1] + prods[2] + fmt.half)
            y = Signal(fmt.bits, name=f"grey{p}")
            # above 2**pw the shifted sum exceeds the grey maximum: saturate
            with m.If(self.en):
                m.d.sync += y.eq(Mux(s[pw:].any(), fmt.max, s[fmt.shift:pw]))
            outs.append(y)
        m.d.comb += self.grey.eq(Cat(*outs))
        return m
