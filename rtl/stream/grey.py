# SPDX-License-Identifier: BSD-2-Clause
"""RGB to grey for several pixels a clock, bit-exact to :mod:`rtl.stream.grey_model`.

``grey = min(255, (wr*R + wg*G + wb*B + 128) >> 8)``. Two pipeline stages,
both advancing only when ``en`` is high so that the converter can sit inside
a stalling pipeline: the products are registered (a DSP48E2 or LUT multiplier
with its output register), then the sum, rounding and saturation.
"""

from amaranth import Cat, Module, Mux, Signal
from amaranth.lib import wiring
from amaranth.lib.wiring import In, Out

__all__ = ["GreyLanes"]


class GreyLanes(wiring.Component):
    """Grey conversion of ``lanes`` pixels in the Xilinx video pixel format.

    Parameters
    ----------
    lanes : int
        Pixels per word, 1..8.

    Attributes
    ----------
    en : In(1)
        Clock enable of both stages.
    rgb : In(24 * lanes)
        Pixel ``p`` in bits ``[24p+23:24p]``: G in ``[7:0]``, B in ``[15:8]``,
        R in ``[23:16]`` (UG934).
    wr, wg, wb : In(8)
        Weights in 1/256; sampled with the pixels in the first stage.
    grey : Out(8 * lanes)
        Grey of pixel ``p`` in bits ``[8p+7:8p]``, ``latency`` enabled clocks
        after its pixel.
    """

    def __init__(self, lanes=4):
        if not isinstance(lanes, int) or isinstance(lanes, bool) or not 1 <= lanes <= 8:
            raise ValueError(f"lanes={lanes!r} must be an int in 1..8")
        self._lanes = lanes
        super().__init__({
            "en": In(1),
            "rgb": In(24 * lanes),
            "wr": In(8), "wg": In(8), "wb": In(8),
            "grey": Out(8 * lanes),
        })

    @property
    def lanes(self):
        return self._lanes

    @property
    def latency(self):
        """Enabled clocks from ``rgb`` to ``grey``."""
        return 2

    def elaborate(self, platform):
        m = Module()
        outs = []
        for p in range(self._lanes):
            px = self.rgb[24 * p:24 * p + 24]
            g, b, r = px[0:8], px[8:16], px[16:24]
            prods = []
            for name, ch, wt in (("r", r, self.wr), ("g", g, self.wg), ("b", b, self.wb)):
                pr = Signal(16, name=f"p{p}_{name}")
                with m.If(self.en):
                    m.d.sync += pr.eq(ch * wt)
                prods.append(pr)
            # 3 * 255 * 255 + 128 < 2**18
            s = Signal(18, name=f"sum{p}")
            m.d.comb += s.eq(prods[0] + prods[1] + prods[2] + 128)
            y = Signal(8, name=f"grey{p}")
            with m.If(self.en):
                m.d.sync += y.eq(Mux(s[16:18].any(), 255, s[8:16]))
            outs.append(y)
        m.d.comb += self.grey.eq(Cat(*outs))
        return m
