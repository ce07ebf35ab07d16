# SPDX-License-Identifier: BSD-2-Clause
"""Peak search, peak-to-sidelobe ratio and sub-pixel peak of the response,
bit-exact with :mod:`rtl.peak_model`.

While the response streams out of the 2-D IFFT (raster order) the unit keeps
the first maximum (a later sample replaces it only when strictly larger:
the model's tie rule), ``S1 = sum r`` and ``S2 = sum r^2``. It then reads the
``e x e`` square around the peak back from the IFFT's working RAM (the
auxiliary port; wrapped addresses) for ``E1``, ``E2``, and computes, with one
sequential multiplier, square root and divider::

    T1 = S1 - E1, T2 = S2 - E2, num = n*peak - T1, D = n*T2 - T1^2
    PSR = min((num << psr_frac) // isqrt(D), 2^psr_width - 1), 0 if num <= 0

The four neighbours of the peak lie inside that square (``e >= 3``); they
are latched as it goes by, and a 3-point parabola per axis
(:class:`ParabolaVertex`, one division each on the same divider, after the
PSR's) gives the sub-pixel offsets ``sub_x``, ``sub_y``
(:func:`rtl.peak_model.subpixel`).

From the last sample to ``done`` that is 460 clocks at the defaults for
the reads and the PSR (121 reads, three 78-clock products, the square root,
the division) and ``2 * (psr_width + 3) = 70`` for the sub-pixel step, 530
in all (``tests/rtl/test_peak.py`` prints it), off the critical stream (the
peak search runs on it).
"""

from types import SimpleNamespace

from amaranth import Cat, Module, Mux, Signal, signed
from amaranth.lib import stream, wiring
from amaranth.lib.wiring import In, Out

from .fft.r22sdf import fft_layout
from .spec.params import FixedParams, ilog2
from .unused import mark_unused
from .peak_model import displacement, peak_model, psr_model, subpixel
from .seqdiv import SeqDivider
from .seqmul import SeqMultiplier
from .seqsqrt import SeqIsqrt

__all__ = ["PeakPsr", "ParabolaVertex", "model", "outputs_model"]


def model(r, params):
    """``(py, px, peak, psr)`` of a response map."""
    py, px, peak = peak_model(r)
    psr, _ = psr_model(r, py, px, params)
    return py, px, peak, psr


def outputs_model(r, params):
    """Every result port of :class:`PeakPsr` for response ``r``, by port name.

    Returns
    -------
    dict
        ``peak``, ``px``, ``py``, ``dx``, ``dy``, ``psr``, ``sub_x``, ``sub_y``
        (Python ints), as the unit holds them when ``done`` pulses.
    """
    py, px, peak, psr = model(r, params)
    dx, dy = displacement(px, py, params)
    sx, sy = subpixel(r, py, px, params)
    return dict(peak=peak, px=px, py=py, dx=dx, dy=dy, psr=psr, sub_x=sx, sub_y=sy)


class ParabolaVertex(wiring.Component):
    """Vertex offset of the parabola through ``(-1, a), (0, b), (1, c)``,
    bit-exact with :func:`rtl.peak_model.subpixel_model`, around a divider
    that it shares (:class:`rtl.seqdiv.SeqDivider`, ``frac`` quotient bits
    or more).

    The model rounds ``y = |c - a| * 2**frac / (2d)``, ``d = 2b - a - c``,
    half away from zero: ``floor(y + 1/2)``, with the sign of ``c - a``, 0
    for ``d <= 0``. Since ``floor(y + 1/2) = (floor(2y) + 1) >> 1``, the
    division it needs is ``(|c - a| << frac) // d``: a dividend that is only
    wiring, and an increment of the quotient instead of an adder before it.

    ``start`` samples ``a``, ``b``, ``c`` (and ``flip``); from the next
    clock on ``dividend`` and ``divisor`` hold that division, and ``q``
    follows the divider's ``quotient``: valid once the divider is done.

    ``b`` must be the largest of the three (it is the peak): then
    ``|c - a| <= d``, so ``2y <= 2**frac``; a ``frac``-bit divider saturates
    on ``2y = 2**frac`` only (and on ``d = 0``, forced to 0), and its
    ``2**frac - 1`` rounds to the same ``2**(frac-1)``. ``flip`` negates the result, which is then the offset of
    ``(c, b, a)`` (the formula is odd in ``c - a``).

    Parameters
    ----------
    width : int
        Signed width of ``a``, ``b``, ``c``.
    frac : int
        Fractional bits of ``q`` (``q`` is ``signed(frac + 1)``).
    """

    def __init__(self, width, frac):
        if not isinstance(frac, int) or frac < 1:
            raise ValueError(f"frac={frac!r} must be a positive int")
        self._w, self._f = width, frac
        super().__init__({
            "start": In(1), "flip": In(1),
            "a": In(signed(width)), "b": In(signed(width)), "c": In(signed(width)),
            # |c - a| < 2**width; d < 2**(width+1) for a peak
            "dividend": Out(width + frac), "divisor": Out(width + 1),
            "quotient": In(frac + 1),
            "q": Out(signed(frac + 1)),
        })

    def elaborate(self, platform):
        m = Module()
        w, f = self._w, self._f
        mag = Signal(w)                 # |c - a|
        neg = Signal()                  # the sign of the result
        d = Signal(signed(w + 2))
        # A register stage between the operands and the divider, so that
        # neither the subtraction nor the abs sits in front of its start
        # compare.
        diff = Signal(signed(w + 1))
        sgn = diff[-1]
        m.d.comb += diff.eq(self.c - self.a)
        with m.If(self.start):
            # |diff| as (diff ^ s) + s: the xor folds into the adder's LUTs
            m.d.sync += [mag.eq((diff ^ sgn.replicate(w + 1)) + sgn), neg.eq(sgn ^ self.flip),
                         d.eq(2 * self.b - self.a - self.c)]
        m.d.comb += [self.dividend.eq(mag << f), self.divisor.eq(d[:w + 1])]
        rounded = Signal(f + 1)
        m.d.comb += rounded.eq((self.quotient + 1) >> 1)
        # d < 0 cannot happen for a peak (b >= a, c)
        zero = d[-1] | (d == 0)
        m.d.comb += self.q.eq(Mux(zero, 0, Mux(neg, -rounded, rounded)))
        return m


class PeakPsr(wiring.Component):
    """Peak, displacement, PSR and sub-pixel offsets of one response map.

    All results (``peak``, ``px``, ``py``, ``dx``, ``dy``, ``psr``,
    ``sub_x``, ``sub_y``) change together, at the clock edge that raises
    ``done`` (a one-clock pulse), and are held until the next map's.

    Parameters
    ----------
    params : FixedParams
        ``psr_exclude`` must be at least 3: the sub-pixel step takes the
        peak's four neighbours from the exclusion square's reads.
    order : str
        The response's order on ``i``: ``"raster"``, or ``"columns"`` (the
        2-D FFT's ``cols_out``: column by column, each column's rows in
        bit-reversed order). In column order a sample equal to the maximum
        so far wins when it comes earlier in raster order, so the peak is
        the model's first maximum in raster order either way.

    Raises
    ------
    ValueError
        If ``params.psr_exclude < 3``, or ``order`` is neither.
    """

    def __init__(self, params=None, *, order="raster"):
        if order not in ("raster", "columns"):
            raise ValueError(f"order={order!r} must be 'raster' or 'columns'")
        self._order = order
        self.params = p = params or FixedParams()
        if p.psr_exclude < 3:
            raise ValueError(f"PeakPsr needs psr_exclude >= 3 (got {p.psr_exclude}): the "
                             "sub-pixel peak reads the peak's neighbours in the exclusion square")
        n = p.n_pixels
        fw = p.fft_width
        nb = ilog2(n)
        self._s1w = fw + nb + 1          # signed sum of n values
        self._s2w = 2 * fw + nb          # unsigned sum of squares
        self.mul = SeqMultiplier(self._s1w + 1, self._s2w + 1, signed=True)
        self._dw = self._s1w + self._s2w + 2
        self.sqrt = SeqIsqrt(self._dw)
        self.div = SeqDivider(self._s1w + nb + 2 + p.psr_frac, (self._dw + 1) // 2, p.psr_width)
        self.vertex = ParabolaVertex(fw, p.subpix_frac)
        # The sub-pixel divisions run on the PSR's divider: a second one
        # sized for them would cost more LUTs than the muxes in front of
        # this one (docs/core.md). It is wide enough for every FixedParams
        # (psr_width >= 8 >= subpix_frac, the quotient bits the vertex needs).
        assert len(self.div.n) >= len(self.vertex.dividend)
        assert len(self.div.d) >= len(self.vertex.divisor)
        assert len(self.div.q) >= p.subpix_frac
        lw, lh = ilog2(p.win_w), ilog2(p.win_h)
        super().__init__({
            "i": In(stream.Signature(fft_layout(fw))),
            "aux_addr": Out(range(n)), "aux_en": Out(1), "aux_data": In(2 * fw),
            "busy": Out(1), "done": Out(1),
            "peak": Out(signed(fw)), "px": Out(lw), "py": Out(lh),
            "dx": Out(signed(lw + 1)), "dy": Out(signed(lh + 1)),
            "psr": Out(p.psr_width),
            "sub_x": Out(signed(p.subpix_frac + 1)), "sub_y": Out(signed(p.subpix_frac + 1)),
        })

    @property
    def subpixel_clocks(self):
        """Clocks the sub-pixel step adds to a map (states ``SUB_X``,
        ``SUB_Y``): each takes the operands (1), starts the divider in the
        next clock, waits for its ``done`` (its latency) and moves on in the
        clock after it (1)."""
        return 2 * (1 + self.div.latency + 1)

    @property
    def order(self):
        """The response order the unit takes (``"raster"`` or ``"columns"``)."""
        return self._order

    def _raster_index(self, k):
        """The raster index (row, column bits) of the ``k``-th sample."""
        p = self.params
        lw, lh = ilog2(p.win_w), ilog2(p.win_h)
        if self._order == "raster":
            return k
        pos, col = k[:lh], k[lh:]
        return Cat(col, Cat(*[pos[lh - 1 - b] for b in range(lh)]))

    def _stream_pass(self, m, streaming):
        """Peak search and ``S1``, ``S2`` on the response stream."""
        fw = self.params.fft_width
        n = self.params.n_pixels
        k = Signal(range(n))
        idx = Signal(range(n))      # the raster index of sample k
        m.d.comb += idx.eq(self._raster_index(k))
        s = SimpleNamespace(best=Signal(signed(fw)), best_k=Signal(range(n)),
                            s1=Signal(signed(self._s1w)), s2=Signal(self._s2w),
                            sq_v=Signal(), sq_last=Signal())
        r = self.i.payload.re
        # the response of a real correlation: its imaginary part is rounding only
        mark_unused(m, "i_im", self.i.payload.im, self.i.payload.inverse)
        sq = Signal(2 * fw)
        sq_first = Signal()
        m.d.sync += [sq.eq(r * r), s.sq_v.eq(0)]
        m.d.comb += self.i.ready.eq(streaming)
        with m.If(self.i.valid & self.i.ready):
            first = self.i.payload.first
            m.d.sync += [s.sq_v.eq(1), sq_first.eq(first), s.sq_last.eq(self.i.payload.last),
                         k.eq(Mux(self.i.payload.last, 0, k + 1))]
            # the first sample is raster index 0 in either order
            with m.If(first):
                m.d.sync += [s.best.eq(r), s.best_k.eq(0), s.s1.eq(r)]
            with m.Else():
                m.d.sync += s.s1.eq(s.s1 + r)
                wins = r > s.best
                if self._order == "columns":
                    wins = wins | ((r == s.best) & (idx < s.best_k))
                with m.If(wins):
                    m.d.sync += [s.best.eq(r), s.best_k.eq(idx)]
        with m.If(s.sq_v):
            m.d.sync += s.s2.eq(Mux(sq_first, sq, s.s2 + sq))
        return s

    def _exclusion_reads(self, m, best_k):
        """The ``e x e`` reads through the auxiliary port: ``E1``, ``E2`` and
        the peak's four neighbours, of which ``x.pair`` shows x's (left,
        right) and, after two clocks of ``x.rotate``, y's (below, above)."""
        p = self.params
        fw, e, half = p.fft_width, p.psr_exclude, p.psr_exclude // 2
        lw, lh = ilog2(p.win_w), ilog2(p.win_h)
        x = SimpleNamespace(i=Signal(range(e + 1)), j=Signal(range(e + 1)), issue=Signal(),
                            e1=Signal(signed(self._s1w)), e2=Signal(self._s2w),
                            sq_v=Signal(), sq_last=Signal())
        rd_v = Signal()
        rd_last = Signal()
        exsq = Signal(2 * fw)
        bx, by = best_k[:lw], best_k[lw:]
        col = (bx + x.i - half)[:lw]     # wraps modulo W
        row = (by + x.j - half)[:lh]
        m.d.comb += [self.aux_addr.eq(Cat(col, row)), self.aux_en.eq(x.issue)]
        rv = self.aux_data[:fw].as_signed()
        m.d.sync += [rd_v.eq(x.issue), rd_last.eq(x.issue & (x.i == e - 1) & (x.j == e - 1)),
                     exsq.eq(rv * rv), x.sq_v.eq(rd_v), x.sq_last.eq(rd_last)]
        with m.If(rd_v):
            m.d.sync += x.e1.eq(x.e1 + rv)
        with m.If(x.sq_v):
            m.d.sync += x.e2.eq(x.e2 + exsq)

        # The neighbours go into a ring of four registers, shifted in as
        # they are read (a neighbour is decoded at the issue, its value
        # latched a clock later). The square is read row by row, so they come
        # as above, left, right, below: (r0, r1, r2, r3) = (ay, ax, cx, cy),
        # x's pair at (r1, r2). Two rotations bring (cy, ay) there: y's pair
        # reversed, which ParabolaVertex's flip undoes. Only r3 needs a mux
        # (rv or r0), where selecting the pair per axis would need two.
        x.rotate = Signal()
        ring = [Signal(signed(fw), name=f"nb_ring{k}") for k in range(4)]
        nb_rd = Signal()
        in_row = (x.j == half) & ((x.i == half - 1) | (x.i == half + 1))   # left, right
        in_col = (x.i == half) & ((x.j == half - 1) | (x.j == half + 1))   # above, below
        m.d.sync += nb_rd.eq(x.issue & (in_row | in_col))
        with m.If(nb_rd | x.rotate):
            m.d.sync += [ring[0].eq(ring[1]), ring[1].eq(ring[2]), ring[2].eq(ring[3]),
                         ring[3].eq(Mux(x.rotate, ring[0], rv))]
        x.pair = ring[1], ring[2]
        return x

    def _psr_states(self, m, go, s, x, next_state):
        """FSM states ``MUL_PEAK``, ``MUL_T2``, ``MUL_T1_T1``, ``SQRT`` and
        ``DIV``: the PSR from the sums. Returns it in a register of its own,
        since the divider goes on to the sub-pixel step."""
        p = self.params
        mul, sqrt, div = self.mul, self.sqrt, self.div
        n = p.n_pixels
        n_side = n - p.psr_exclude ** 2
        t1 = Signal(signed(self._s1w + 1))
        t2 = Signal(self._s2w)
        num = Signal(signed(self._s1w + ilog2(n) + 2))
        prod2 = Signal(signed(len(mul.p)))
        dval = Signal(self._dw)
        psr = Signal.like(self.psr)
        # the three products in turn on one multiplier
        t_eq = [t1.eq(s.s1 - x.e1), t2.eq(s.s2 - x.e2)]   # E1, E2 are final by now
        steps = (("MUL_PEAK", n_side, s.best, t_eq, [num.eq(mul.p - t1)], "MUL_T2"),
                 ("MUL_T2", n_side, t2, [], [prod2.eq(mul.p)], "MUL_T1_T1"),
                 ("MUL_T1_T1", t1, t1, [], [dval.eq(prod2 - mul.p)], "SQRT"))
        for state, a, b, on_start, on_done, after in steps:
            with m.State(state):
                with m.If(go):
                    m.d.comb += [mul.start.eq(1), mul.a.eq(a), mul.b.eq(b)]
                    m.d.sync += [*on_start, go.eq(0)]
                with m.If(mul.done):
                    m.d.sync += [*on_done, go.eq(1)]
                    m.next = after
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
                top = (1 << p.psr_width) - 1
                m.d.sync += [psr.eq(Mux(num <= 0, 0, Mux(dval == 0, top, div.q))), go.eq(1)]
                m.next = next_state
        return psr

    def _subpixel_states(self, m, go, best, x, next_state):
        """FSM states ``SUB_X`` then ``SUB_Y``: one vertex division per axis
        on the PSR's divider. Returns the two results, ``sub_x`` kept in a
        register so that every output can change at once in ``FINISH``,
        ``sub_y`` straight from the vertex (held until its next start)."""
        vx, div = self.vertex, self.div
        sub_x = Signal.like(self.sub_x)
        operands = Signal()     # the vertex has its operands: start the divider
        m.d.sync += operands.eq(vx.start)
        a, c = x.pair
        m.d.comb += [vx.a.eq(a), vx.b.eq(best), vx.c.eq(c), vx.quotient.eq(div.q)]
        for state, after in (("SUB_X", "SUB_Y"), ("SUB_Y", next_state)):
            with m.State(state):
                m.d.comb += [div.start.eq(operands), div.n.eq(vx.dividend),
                             div.d.eq(vx.divisor)]
                with m.If(go):
                    m.d.comb += vx.start.eq(1)
                    m.d.sync += go.eq(0)
                if state == "SUB_X":
                    # x's pair is sampled at the start; rotate y's in (two steps)
                    m.d.comb += x.rotate.eq(go | operands)
                else:
                    m.d.comb += vx.flip.eq(1)     # y's pair comes reversed
                with m.If(div.done):
                    if state == "SUB_X":
                        m.d.sync += sub_x.eq(vx.q)
                    m.d.sync += go.eq(1)
                    m.next = after
        return sub_x, vx.q

    def elaborate(self, platform):
        m = Module()
        p = self.params
        W, H = p.win_w, p.win_h
        lw = ilog2(W)
        e = p.psr_exclude
        m.submodules.mul = self.mul
        m.submodules.sqrt = self.sqrt
        m.submodules.div = self.div
        m.submodules.vertex = self.vertex

        streaming = Signal()   # the sequencer is in STREAM: the response may flow
        s = self._stream_pass(m, streaming)
        best = s.best
        bx, by = s.best_k[:lw], s.best_k[lw:]
        x = self._exclusion_reads(m, s.best_k)

        go = Signal()   # start the next state's operation
        m.d.sync += self.done.eq(0)   # a pulse, with the results it announces
        with m.FSM() as fsm:
            with m.State("STREAM"):
                with m.If(s.sq_v & s.sq_last):
                    m.d.sync += [x.i.eq(0), x.j.eq(0), x.e1.eq(0), x.e2.eq(0)]
                    m.next = "EXCLUDE"
            with m.State("EXCLUDE"):
                with m.If(~((x.j == e) & (x.i == 0))):
                    m.d.comb += x.issue.eq(1)
                    with m.If(x.i == e - 1):
                        m.d.sync += [x.i.eq(0), x.j.eq(x.j + 1)]
                    with m.Else():
                        m.d.sync += x.i.eq(x.i + 1)
                with m.If(x.sq_v & x.sq_last):
                    m.d.sync += go.eq(1)
                    m.next = "MUL_PEAK"
            psr = self._psr_states(m, go, s, x, "SUB_X")
            sub_x, sub_y = self._subpixel_states(m, go, best, x, "FINISH")
            with m.State("FINISH"):
                m.d.sync += [
                    self.psr.eq(psr),
                    self.peak.eq(best),
                    self.px.eq(bx), self.py.eq(by),
                    self.dx.eq(Mux(bx >= W // 2, bx - W, bx)),
                    self.dy.eq(Mux(by >= H // 2, by - H, by)),
                    self.sub_x.eq(sub_x), self.sub_y.eq(sub_y),
                    self.done.eq(1),
                ]
                m.next = "STREAM"
        m.d.comb += [streaming.eq(fsm.ongoing("STREAM")), self.busy.eq(~streaming)]
        return m
