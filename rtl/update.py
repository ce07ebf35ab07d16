# SPDX-License-Identifier: BSD-2-Clause
"""Filter update and the division ``Hc = A / (B + reg)`` (paper eqs. 5-7),
bit-exact with :mod:`rtl.update_model`.

Update pass (``start_update``): the spectrum ``F`` of the window at the new
position streams in raster order; for every half-plane sample (``u <= W/2``)
the unit reads A and B, forms ``G*conj(F)`` and ``|F|^2`` on one multiplier
(four products in turn; G from the Gauss ROM, one quadrant with folded
addresses), writes ``A' = A - (A >> eta_shift) + (TA >> eta_shift)`` and the
same for B (``eta = 2**-eta_shift``: shifts only) back, and divides both parts
of ``A'`` by ``B' + reg`` on two sequential dividers (``h_width - 1``
quotient bits each, in parallel); the other samples are dropped. Derive pass
(``start_derive``): the same division for every entry from the A and B in the
store (after the PS wrote them).

One entry costs about ``cycles_per_entry`` clocks, most of them the
dividers' ``h_width`` clocks; with the default parameters (64x64 window,
64-bit H) an update is about 2112 x 74 = 156 k clocks, the largest item of
the frame budget.
"""

from amaranth import Module, Mux, Signal, signed
from amaranth.lib import stream, wiring
from amaranth.lib.memory import Memory
from amaranth.lib.wiring import In, Out

from .arith import saturate
from .fft.r22sdf import fft_layout
from .spec.gauss import gauss_quadrant
from .spec.params import FixedParams, ilog2
from .unused import mark_unused
from .seqdiv import SeqDivider
from .update_model import divide_model, update_model

__all__ = ["UpdateUnit", "model", "divide"]

model = update_model
divide = divide_model


class UpdateUnit(wiring.Component):
    """A/B update and Hc division over the coefficient store's PL port.

    Parameters
    ----------
    params : FixedParams
    """

    def __init__(self, params=None):
        self.params = p = params or FixedParams()
        cw, hw = p.coef_width, p.h_width
        self.div_re = SeqDivider(cw + p.h_frac, cw + 1, hw - 1)
        self.div_im = SeqDivider(cw + p.h_frac, cw + 1, hw - 1)
        super().__init__({
            "i": In(stream.Signature(fft_layout(p.fft_width))),
            "start_update": In(1),
            "start_derive": In(1),
            "busy": Out(1),
            "done": Out(1),
            "addr": Out(range(p.n_coef)),
            "rd_a_re": In(signed(cw)), "rd_a_im": In(signed(cw)), "rd_b": In(signed(cw)),
            "wd_a_re": Out(signed(cw)), "wd_a_im": Out(signed(cw)), "wd_b": Out(signed(cw)),
            "wd_h_re": Out(signed(hw)), "wd_h_im": Out(signed(hw)),
            "we_ab": Out(1), "we_h": Out(1),
            "coef_saturated": Out(1), "div_by_zero": Out(1),
        })

    @property
    def cycles_per_entry(self):
        """Clocks per half-plane entry in an update pass (the divider's
        latency dominates)."""
        return 6 + 1 + self.div_re.latency + 2

    @property
    def derive_cycles_per_entry(self):
        """Clocks per half-plane entry in a derive pass (``h_from_ps``): read,
        latch, the divider, write (measured exactly by tests/rtl/test_update.py)."""
        return 2 + 1 + self.div_re.latency + 1

    def elaborate(self, platform):
        m = Module()
        p = self.params
        W, H = p.win_w, p.win_h
        lw, lh = ilog2(W), ilog2(H)
        cw, fw = p.coef_width, p.fft_width
        e = p.eta_shift
        sa = p.coef_frac - p.gauss_frac - p.fft_frac
        sb = p.coef_frac - 2 * p.fft_frac
        m.submodules.div_re = dr = self.div_re
        m.submodules.div_im = di = self.div_im

        quad = gauss_quadrant(p)
        qh, qw = quad.shape
        grom = Memory(shape=p.gauss_frac + 1, depth=qh * qw, init=[int(v) for v in quad.reshape(-1)])
        m.submodules.gauss = grom
        g_rd = grom.read_port()

        u = Signal(lw)
        v = Signal(lh)
        k = Signal(range(p.n_coef))
        mode_derive = Signal()
        fr = Signal(signed(fw))
        fi = Signal(signed(fw))
        last_in = Signal()
        a_re = Signal(signed(cw))
        a_im = Signal(signed(cw))
        b = Signal(signed(cw))
        g = Signal(p.gauss_frac + 1)
        ma = Signal(signed(fw + 1))
        mb = Signal(signed(fw + 1))
        prod = Signal(signed(2 * fw + 2))
        m.d.sync += prod.eq(ma * mb)
        p_gr = Signal(signed(2 * fw + 2))
        p_gi = Signal(signed(2 * fw + 2))
        p_rr = Signal(signed(2 * fw + 2))
        na_re = Signal(signed(cw))
        na_im = Signal(signed(cw))
        nb = Signal(signed(cw))
        dpos = Signal()
        sign_re = Signal()
        sign_im = Signal()

        # G folded address of the sample being processed: (min(v, H - v), u),
        # u <= W/2 for every half-plane sample
        su = Signal(lw)
        sv = Signal(lh)
        gv = Mux(sv > H // 2, (H - sv)[:lh], sv)
        m.d.comb += [g_rd.addr.eq(gv * qw + su), self.addr.eq(k)]

        # the update arithmetic, combinational from the latched operands
        ta_r = p_gr << sa
        ta_i = -(p_gi << sa)
        tb = (p_rr + prod) << sb     # prod holds Fi*Fi in the cycle this is used
        ur, o1 = saturate(m, a_re - (a_re >> e) + (ta_r >> e), cw, name="ar")
        ui, o2 = saturate(m, a_im - (a_im >> e) + (ta_i >> e), cw, name="ai")
        ub, o3 = saturate(m, b - (b >> e) + (tb >> e), cw, name="b")

        # the spectrum is counted from the update's own start, in order
        mark_unused(m, "i_framing", self.i.payload.first, self.i.payload.inverse)
        with m.FSM() as fsm:
            with m.State("IDLE"):
                with m.If(self.start_update):
                    m.d.sync += [mode_derive.eq(0), k.eq(0), u.eq(0), v.eq(0)]
                    m.next = "WAIT_F"
                with m.Elif(self.start_derive):
                    m.d.sync += [mode_derive.eq(1), k.eq(0), u.eq(0), v.eq(0)]
                    m.next = "READ"
            with m.State("WAIT_F"):
                m.d.comb += self.i.ready.eq(1)
                with m.If(self.i.valid):
                    take = u <= W // 2
                    m.d.sync += [fr.eq(self.i.payload.re), fi.eq(self.i.payload.im),
                                 last_in.eq(self.i.payload.last), su.eq(u), sv.eq(v)]
                    with m.If(u == W - 1):
                        m.d.sync += [u.eq(0), v.eq(v + 1)]
                    with m.Else():
                        m.d.sync += u.eq(u + 1)
                    with m.If(take):
                        m.next = "READ"
                    with m.Elif(self.i.payload.last):
                        m.d.comb += self.done.eq(1)
                        m.next = "IDLE"
            with m.State("READ"):   # entry k and its G are addressed; data next clock
                m.next = "LATCH"
            with m.State("LATCH"):
                m.d.sync += [a_re.eq(self.rd_a_re), a_im.eq(self.rd_a_im), b.eq(self.rd_b),
                             g.eq(g_rd.data)]
                with m.If(mode_derive):
                    m.d.sync += [na_re.eq(self.rd_a_re), na_im.eq(self.rd_a_im), nb.eq(self.rd_b)]
                    m.next = "DIV_START"
                with m.Else():
                    m.next = "MUL_G_FR"
            with m.State("MUL_G_FR"):
                m.d.comb += [ma.eq(g), mb.eq(fr)]
                m.next = "MUL_G_FI"
            with m.State("MUL_G_FI"):
                m.d.comb += [ma.eq(g), mb.eq(fi)]
                m.d.sync += p_gr.eq(prod)
                m.next = "MUL_FR_FR"
            with m.State("MUL_FR_FR"):
                m.d.comb += [ma.eq(fr), mb.eq(fr)]
                m.d.sync += p_gi.eq(prod)
                m.next = "MUL_FI_FI"
            with m.State("MUL_FI_FI"):
                m.d.comb += [ma.eq(fi), mb.eq(fi)]
                m.d.sync += p_rr.eq(prod)
                m.next = "WRITE_AB"
            with m.State("WRITE_AB"):  # prod = Fi*Fi: write A', B'
                m.d.comb += [self.wd_a_re.eq(ur), self.wd_a_im.eq(ui), self.wd_b.eq(ub),
                             self.we_ab.eq(1), self.coef_saturated.eq(o1 | o2 | o3)]
                m.d.sync += [na_re.eq(ur), na_im.eq(ui), nb.eq(ub)]
                m.next = "DIV_START"
            with m.State("DIV_START"):
                d = Signal(signed(cw + 2))
                m.d.comb += d.eq(nb + p.reg_q)
                abs_re = Mux(na_re < 0, -na_re, na_re)
                abs_im = Mux(na_im < 0, -na_im, na_im)
                m.d.comb += [dr.start.eq(1), dr.n.eq(abs_re << p.h_frac), dr.d.eq(d),
                             di.start.eq(1), di.n.eq(abs_im << p.h_frac), di.d.eq(d)]
                m.d.sync += [dpos.eq(d > 0), sign_re.eq(na_re < 0), sign_im.eq(na_im < 0)]
                m.next = "WAIT_DIV"
            with m.State("WAIT_DIV"):
                with m.If(dr.done):
                    m.next = "WRITE_H"
            with m.State("WRITE_H"):
                qr = Mux(sign_re, -dr.q, dr.q)
                qi = Mux(sign_im, -di.q, di.q)
                m.d.comb += [self.wd_h_re.eq(Mux(dpos, qr, 0)), self.wd_h_im.eq(Mux(dpos, qi, 0)),
                             self.we_h.eq(1), self.div_by_zero.eq(~dpos)]
                last_entry = k == p.n_coef - 1
                m.d.sync += k.eq(Mux(last_entry, 0, k + 1))
                with m.If(mode_derive):
                    with m.If(last_entry):
                        m.d.comb += self.done.eq(1)
                        m.next = "IDLE"
                    with m.Else():
                        m.next = "READ"
                with m.Else():
                    with m.If(last_in):
                        m.d.comb += self.done.eq(1)
                        m.next = "IDLE"
                    with m.Else():
                        m.next = "WAIT_F"
        m.d.comb += self.busy.eq(~fsm.ongoing("IDLE"))
        return m
