# SPDX-License-Identifier: BSD-2-Clause
"""Streaming radix-2^2 single-path delay-feedback FFT core (R2^2SDF).

One complex sample per clock in natural order, one per clock out in
bit-reversed order, transforms back to back with no gap. The arithmetic is
:func:`rtl.fft.model.fft1d` bit for bit: see that module for the structure,
the per-stage scaling and the rounding.

Pipeline and flow control
-------------------------
The whole pipeline advances in lock step: one *slot* per enabled clock. A slot
carries a real sample, or a phantom (zero) sample used to flush the last
transform out when the input goes idle at a transform boundary. Samples of a
transform must arrive in order; a gap inside a transform simply pauses the
pipeline (``i.ready`` stays high, nothing moves until the next sample). When
the input is idle at a boundary while outputs are still inside, the core runs
one phantom transform (``N`` slots, ``i.ready`` low meanwhile) to push them
out, unless ``hold`` says more transforms follow. Output back-pressure
(``o.ready`` low while ``o.valid``) pauses
everything, input included.

Delay lines of up to 32 entries are shift registers (SRL32 on UltraScale+);
longer ones are circular buffers in block RAM with a non-transparent read
port, which reads the entry written ``depth - 1`` slots earlier.

Framing
-------
``first`` and ``last`` of the output are regenerated from a counter (first
is bin 0, last is bin ``bitrev(N-1) = N-1``). On the input they are checked:
``first`` must come with the first sample of a transform and ``last`` with
the last; a violation sets the sticky ``framing_error`` (the core does not
realign). ``inverse`` travels with every sample and selects conjugated
twiddles and ``+j`` in BF2II for that sample; keep it constant within a
transform.

``overflow`` is sticky: set when any stage saturates a real sample; ``clear``
resets both sticky flags.
"""

from amaranth import Cat, Module, Mux, Signal, signed
from amaranth.lib import data, stream, wiring
from amaranth.lib.memory import Memory
from amaranth.lib.wiring import In, Out

from ..arith import round_shift, saturate
from ..spec.fixed import ROUNDING_MODES
from ..spec.params import ilog2, is_pow2
from .model import fft1d, stage_plan, twiddle_table

__all__ = ["R22SDF", "fft_layout", "SRL_MAX"]

#: Delay lines up to this depth are shift registers, longer ones block RAM.
SRL_MAX = 32


def fft_layout(width):
    """Payload of the FFT streams."""
    return data.StructLayout({
        "re": signed(width),
        "im": signed(width),
        "inverse": 1,
        "first": 1,
        "last": 1,
    })


def _slot_layout(width):
    return data.StructLayout({"re": signed(width), "im": signed(width), "inv": 1, "real": 1})


class R22SDF(wiring.Component):
    """N-point R2^2SDF FFT/IFFT core.

    Parameters
    ----------
    n : int
        Transform size, a power of two from 8 to 1024.
    width : int
        Real and imaginary width of input, output and every stage.
    twiddle_width : int
        Signed twiddle width (``twiddle_width - 2`` fractional bits).
    scaling : tuple of int or None
        Right shift (0 or 1) after each of the ``log2 n`` butterfly stages;
        ``None`` is 1 everywhere (1/N overall).
    rounding : str
        ``"trunc"``, ``"half_up"`` or ``"convergent"``.

    Attributes
    ----------
    i : In(stream.Signature(fft_layout(width)))
    o : Out(stream.Signature(fft_layout(width)))
    overflow, framing_error : Out(1), sticky
    clear : In(1)
    hold : In(1)
        More samples of the stream follow: at a transform boundary with no
        input, wait for them instead of flushing (the next transform's
        samples push the outputs out just as phantoms would, so a slow
        stream of several transforms costs no phantom transform between
        them). Low, the core flushes at every idle boundary.
    """

    def __init__(self, n=64, *, width=32, twiddle_width=18, scaling=None, rounding="convergent"):
        if not is_pow2(n) or not 8 <= n <= 1024:
            raise ValueError(f"n={n!r} must be a power of two from 8 to 1024")
        if not isinstance(width, int) or not 8 <= width <= 32:
            raise ValueError(f"width={width!r} must be an int in 8..32")
        if not isinstance(twiddle_width, int) or not 6 <= twiddle_width <= 30:
            raise ValueError(f"twiddle_width={twiddle_width!r} must be an int in 6..30")
        stages = ilog2(n)
        if scaling is None:
            scaling = (1,) * stages
        scaling = tuple(scaling)
        if len(scaling) != stages or not all(s in (0, 1) for s in scaling):
            raise ValueError(f"scaling={scaling!r} must be {stages} shifts of 0 or 1")
        if rounding not in ROUNDING_MODES:
            raise ValueError(f"rounding={rounding!r} is not one of {ROUNDING_MODES}")
        self._n = n
        self._width = width
        self._tw = twiddle_width
        self._scaling = scaling
        self._rounding = rounding
        self._plan = stage_plan(n)
        super().__init__({
            "i": In(stream.Signature(fft_layout(width))),
            "o": Out(stream.Signature(fft_layout(width))),
            "overflow": Out(1),
            "framing_error": Out(1),
            "clear": In(1),
            "hold": In(1),
        })

    @property
    def n(self):
        return self._n

    @property
    def width(self):
        return self._width

    @property
    def latency(self):
        """Clocks from the first input sample of a transform to its first
        output sample when the stream runs without gaps."""
        total = 0
        for kind, m in self._plan:
            if kind == "bf2i":
                total += m // 2 + 1
            elif kind == "bf2ii":
                total += m // 4 + 1
            else:
                total += 3
        return total

    def model(self, re, im, inverse=False):
        """The bit-exact model of this configuration (bit-reversed output)."""
        return fft1d(re, im, self._n, width=self._width, twiddle_width=self._tw,
                     scaling=self._scaling, rounding=self._rounding, inverse=inverse)

    # -- building blocks -----------------------------------------------------

    def _delay(self, m, x, depth, en, name):
        """``x`` delayed by ``depth`` enabled slots."""
        if depth <= SRL_MAX:
            prev = x
            for k in range(depth):
                # no reset: lets synthesis use SRLs; stale contents after a
                # reset never reach the output (see the warm-up counter)
                r = Signal(len(x), name=f"{name}_d{k}", reset_less=True)
                with m.If(en):
                    m.d.sync += r.eq(prev)
                prev = r
            return prev
        mem = Memory(shape=len(x), depth=depth - 1, init=[])
        m.submodules[name] = mem
        wp = mem.write_port()
        rp = mem.read_port()  # non-transparent: returns the entry before this write
        ptr = Signal(range(depth - 1), name=f"{name}_ptr")
        m.d.comb += [wp.addr.eq(ptr), rp.addr.eq(ptr), wp.data.eq(x), wp.en.eq(en), rp.en.eq(en)]
        with m.If(en):
            m.d.sync += ptr.eq(Mux(ptr == depth - 2, 0, ptr + 1))
        return rp.data

    def _counter(self, m, period, lprev, en, name):
        cnt = Signal(range(period), init=(-lprev) % period, name=name)
        with m.If(en):
            m.d.sync += cnt.eq(Mux(cnt == period - 1, 0, cnt + 1))
        return cnt

    def _bf(self, m, x, en, kind, blk, shift, lprev, idx, ovf):
        w = self._width
        lay = _slot_layout(w)
        span = blk // 2 if kind == "bf2i" else blk // 4
        period = 2 * span if kind == "bf2i" else blk
        cnt = self._counter(m, period, lprev, en, f"bf{idx}_cnt")
        lg = ilog2(span)
        second = cnt[lg]
        d_in = Signal(lay, name=f"bf{idx}_din")
        a = data.View(lay, self._delay(m, d_in.as_value(), span, en, f"bf{idx}_dl"))
        if kind == "bf2ii":
            rot = cnt[lg + 1]  # second half of the block: lower input times -j (+j inverse)
            vr = Mux(rot, Mux(x.inv, -x.im, x.im), x.re)
            vi = Mux(rot, Mux(x.inv, x.re, -x.re), x.im)
        else:
            vr, vi = x.re, x.im
        outs = []
        for nm, val in (("sr", a.re + vr), ("si", a.im + vi), ("dr", a.re - vr), ("di", a.im - vi)):
            v, o = saturate(m, round_shift(val, shift, self._rounding), w, name=f"bf{idx}_{nm}")
            outs.append((v, o))
        (sr, o1), (si, o2), (dr, o3), (di, o4) = outs
        y = Signal(lay, name=f"bf{idx}_out")
        with m.If(second):
            m.d.comb += [d_in.re.eq(dr), d_in.im.eq(di), d_in.inv.eq(x.inv), d_in.real.eq(x.real)]
        with m.Else():
            m.d.comb += d_in.eq(x)
        with m.If(en):
            with m.If(second):
                m.d.sync += [y.re.eq(sr), y.im.eq(si), y.inv.eq(x.inv), y.real.eq(x.real)]
            with m.Else():
                m.d.sync += y.eq(a)
        m.d.comb += ovf.eq(en & second & x.real & (o1 | o2 | o3 | o4))
        return y

    def _twiddle(self, m, x, en, blk, lprev, idx, ovf):
        n, w, t = self._n, self._width, self._tw
        tf = t - 2
        lay = _slot_layout(w)
        cnt = self._counter(m, blk, lprev, en, f"tw{idx}_cnt")
        c_all, d_all = twiddle_table(n, t)
        q = blk // 4
        init = []
        for p in range(blk):
            k1, k2, n3 = p // (blk // 2), (p // q) % 2, p % q
            e = (n3 * (k1 + 2 * k2)) % blk
            init.append({"c": int(c_all[e * n // blk]), "d": int(d_all[e * n // blk])})
        rom_lay = data.StructLayout({"c": signed(t), "d": signed(t)})
        rom = Memory(shape=rom_lay, depth=blk, init=init)
        m.submodules[f"tw{idx}_rom"] = rom
        rp = rom.read_port()
        m.d.comb += [rp.addr.eq(cnt), rp.en.eq(en)]
        x1 = Signal(lay, name=f"tw{idx}_x1")
        with m.If(en):
            m.d.sync += x1.eq(x)
        # Products without negations in front of the multipliers; the
        # conjugate for the inverse is applied in the adders.
        pw = w + t
        p_ac = Signal(signed(pw), name=f"tw{idx}_ac")
        p_bd = Signal(signed(pw), name=f"tw{idx}_bd")
        p_ad = Signal(signed(pw), name=f"tw{idx}_ad")
        p_bc = Signal(signed(pw), name=f"tw{idx}_bc")
        meta = Signal(2, name=f"tw{idx}_meta")
        with m.If(en):
            m.d.sync += [p_ac.eq(x1.re * rp.data.c), p_bd.eq(x1.im * rp.data.d),
                         p_ad.eq(x1.re * rp.data.d), p_bc.eq(x1.im * rp.data.c),
                         meta.eq(Cat(x1.inv, x1.real))]
        inv, real = meta[0], meta[1]
        re_sum = Mux(inv, p_ac + p_bd, p_ac - p_bd)
        im_sum = Mux(inv, p_bc - p_ad, p_bc + p_ad)
        vr, o1 = saturate(m, round_shift(re_sum, tf, self._rounding), w, name=f"tw{idx}_r")
        vi, o2 = saturate(m, round_shift(im_sum, tf, self._rounding), w, name=f"tw{idx}_i")
        y = Signal(lay, name=f"tw{idx}_out")
        with m.If(en):
            m.d.sync += [y.re.eq(vr), y.im.eq(vi), y.inv.eq(inv), y.real.eq(real)]
        m.d.comb += ovf.eq(en & real & (o1 | o2))
        return y

    # -- the core ------------------------------------------------------------

    def elaborate(self, platform):
        m = Module()
        n, w = self._n, self._width
        lay = _slot_layout(w)

        en = Signal()
        g = Signal(range(n))          # input slot index within a transform
        flush = Signal()              # running a phantom transform
        inflight = Signal(range(2 * n + 2 * self.latency + 2))  # real samples inside
        warm = Signal()
        warm_cnt = Signal(range(self.latency + 1))
        taken = Signal()              # the output register was consumed, awaiting a slot
        oc = Signal(range(n))         # output framing counter

        x0 = Signal(lay)
        take_real = Signal()
        flush_start = Signal()
        stall = Signal()

        # -- stages --
        x = x0
        lprev = 0
        ovfs = []
        bf_i = 0
        for kind, blk in self._plan:
            ovf = Signal(name=f"ovf{len(ovfs)}")
            ovfs.append(ovf)
            if kind in ("bf2i", "bf2ii"):
                x = self._bf(m, x, en, kind, blk, self._scaling[bf_i], lprev, len(ovfs), ovf)
                bf_i += 1
                lprev += (blk // 2 if kind == "bf2i" else blk // 4) + 1
            else:
                x = self._twiddle(m, x, en, blk, lprev, len(ovfs), ovf)
                lprev += 3
        y = x

        out_real = y.real & warm & ~taken
        m.d.comb += [
            stall.eq(out_real & ~self.o.ready),
            flush_start.eq((g == 0) & ~flush & ~self.i.valid & (inflight != 0) & ~self.hold),
            take_real.eq(self.i.valid & ~flush & ~stall),
            en.eq(~stall & (take_real | flush | flush_start)),
            self.i.ready.eq(~stall & ~flush),
        ]
        with m.If(take_real):
            m.d.comb += [x0.re.eq(self.i.payload.re), x0.im.eq(self.i.payload.im),
                         x0.inv.eq(self.i.payload.inverse), x0.real.eq(1)]

        with m.If(en):
            m.d.sync += g.eq(Mux(g == n - 1, 0, g + 1))
            with m.If(flush & (g == n - 1)):
                m.d.sync += flush.eq(0)
            with m.Elif(flush_start):
                m.d.sync += flush.eq(1)
            with m.If(~warm):
                m.d.sync += warm_cnt.eq(warm_cnt + 1)
                with m.If(warm_cnt == self.latency - 1):
                    m.d.sync += warm.eq(1)

        # output handshake: the output register holds one slot; it may be
        # accepted while the pipeline waits, so remember that it was taken.
        accepted = Signal()
        m.d.comb += [
            self.o.valid.eq(out_real),
            self.o.payload.re.eq(y.re),
            self.o.payload.im.eq(y.im),
            self.o.payload.inverse.eq(y.inv),
            self.o.payload.first.eq(oc == 0),
            self.o.payload.last.eq(oc == n - 1),
            accepted.eq(self.o.valid & self.o.ready),
        ]
        with m.If(en):
            m.d.sync += taken.eq(0)
        with m.Elif(accepted):
            m.d.sync += taken.eq(1)
        with m.If(accepted):
            m.d.sync += oc.eq(Mux(oc == n - 1, 0, oc + 1))
        m.d.sync += inflight.eq(inflight + (take_real & en) - accepted)

        # sticky flags
        bad_frame = take_real & en & ((self.i.payload.first != (g == 0)) |
                                      (self.i.payload.last != (g == n - 1)))
        any_ovf = Signal()
        m.d.comb += any_ovf.eq(Cat(*ovfs).any() if ovfs else 0)
        with m.If(self.clear):
            m.d.sync += [self.overflow.eq(0), self.framing_error.eq(0)]
        with m.Else():
            with m.If(any_ovf):
                m.d.sync += self.overflow.eq(1)
            with m.If(bad_frame):
                m.d.sync += self.framing_error.eq(1)
        return m
