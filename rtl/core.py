# SPDX-License-Identifier: BSD-2-Clause
"""The tracker core: everything between the captured big window and the new
position, A, B and Hc (paper Fig. 3 and 4, red and blue blocks), as one
time-multiplexed datapath.

Per captured frame, with ``operate`` set (from the arrival of the big-window
rows the tracking passes read, or ``big_done``; ``docs/core.md``, "Position
latency"):

1. TRACK: the window reader replays the tracking window (the centre of the
   big window) twice into the preprocessor; its output runs through the 2-D
   FFT; the spectrum leaves the FFT through the correlation multiplier
   (``F * Hc``) straight back into the same FFT's input as an inverse
   block; the response leaves into the peak/PSR unit, which also reads the
   peak's neighbourhood back through the FFT's auxiliary port.
2. The new position: ``clamp(position + wrapped displacement)`` if ``track``,
   published (POSITION, the ``position`` interrupt, LATENCY) before the update.
3. UPDATE (``update`` set and ``PSR >= PSR_THRESHOLD``, a threshold of 0
   always passes): the window at the new position, read from the same big
   window, preprocessed and transformed, feeds the update unit, which
   rewrites A and B and derives Hc.

One 2-D FFT instance, one preprocessor and one window reader serve all of
it; the frame's budget is what pays for the sharing (``docs/core.md``).
Other commands: PATCH (copy the patch around the position from the big
window into BRAM PATCH TO PS, on the frame after ``capture_patch``) and
DERIVE (Hc from the A and B the PS wrote).

Control plane (issue 12, ``docs/core.md``): a capture is asked for only
when the front end knows the frame size and the position lies in that
frame, so the clamps never see a size of 0; a position outside the frame
(INIT_POS, or one left from an older frame size) is clamped into it while
idle (``ev_pos_clamped``); a change of the frame size is reported
(``ev_size_changed``); ``h_from_ps`` and ``start_at_init`` sent while busy
wait until the core is idle; PS writes to A and B while busy are refused
(``ev_ps_write_refused``, in :class:`CoefStore`).

Hc is written only by the update and derive passes, which run after the
tracking read of Hc and never concurrently with it (one sequencer): it
cannot be torn, so it is not double-buffered.
"""

from amaranth import Cat, Const, Module, Mux, Signal, signed
from amaranth.lib import stream, wiring
from amaranth.lib.memory import Memory
from amaranth.lib.wiring import In, Out

from .cmul import CorrelationMultiplier
from .coef_store import CoefStore
from .fft.fft2d import FFT2D
from .spec.memories import ram_attrs
from .spec.params import X_WIDTH, Y_WIDTH, FixedParams
from .spec.regmap import (COAST_RATE_WIDTH, DECIM_WIDTH, SCALE_LIMIT_WIDTH, SCALE_MARGIN_FRAC,
                          SCALE_MARGIN_WIDTH, SCALE_STEP_FRAC, SCALE_STEP_WIDTH, SIZE_FRAC,
                          SIZE_WIDTH, VELOCITY_WIDTH, by_name)
from .spec.params import BOX_SIZE_WIDTH
from .scale_model import one as scale_one
from .seqmul import SeqMultiplier
from .stream import widthconv
from .stream.frontend import WIN_SEEN_DELAY
from .patch_store import PatchStore
from .peak import PeakPsr
from .preproc import Preprocessor
from .update import UpdateUnit
from .window_reader import COORD, FH_WIDTH, FW_WIDTH, WindowReader

__all__ = ["TrackerCore", "big_layout"]


def big_layout(params):
    """Payload of the front end's big-window stream
    (:func:`rtl.stream.widthconv.big_layout` for these parameters)."""
    return widthconv.big_layout(params.win_w, params.win_h, params.grey_bits)


class TrackerCore(wiring.Component):
    """Sequencer and datapath of the tracker.

    Parameters
    ----------
    params : FixedParams

    Attributes
    ----------
    big : In(stream.Signature(big_layout(params)))
        The front end's big-window pixels; ``big_done``, ``big_abort``,
        ``frame_w``, ``frame_h``, ``sof``, ``in_sync`` come with them.
    capture, pos_x, pos_y : Out
        To the front end.
    bram_coef, bram_patch : In(BramPortSignature(32, clock=False))
        The PS's BRAM ports of :class:`CoefStore` and :class:`PatchStore`
        (domains ``coef`` and ``patch``).

    Coordinates and frame sizes are ``X_WIDTH`` and ``Y_WIDTH`` bits wide
    (:mod:`rtl.spec.params`); the other ports are the register file's
    controls, status and events.
    """

    def __init__(self, params=None):
        self.params = p = params or FixedParams()
        if not isinstance(p, FixedParams):
            raise TypeError(f"params must be FixedParams, got {type(p).__name__}")
        self.reader = WindowReader(p)
        self.pre = Preprocessor(p)
        self.fft = FFT2D(p.win_w, p.win_h, width=p.fft_width, twiddle_width=p.twiddle_width,
                         row_scaling=p.fft_row_scaling, col_scaling=p.fft_col_scaling,
                         rounding=p.fft_rounding)
        self.cmul = CorrelationMultiplier(p)
        # the response leaves the inverse FFT in column order, straight from
        # its column pass (no raster read-out pass before the peak search)
        self.peakunit = PeakPsr(p, order="columns")
        self.upd = UpdateUnit(p)
        self.coef = CoefStore(p)
        self.patch = PatchStore(p)
        super().__init__({
            # from the video front end
            "big": In(stream.Signature(big_layout(p))),
            "big_done": In(1),
            "big_abort": In(1),
            "frame_w": In(X_WIDTH), "frame_h": In(Y_WIDTH),
            "sof": In(1),
            "in_sync": In(1),
            # the front end passed a pixel of the captured frame's tracking window
            "win_seen": In(1),
            # to the video front end
            "capture": Out(1),
            "pos_x": Out(X_WIDTH), "pos_y": Out(Y_WIDTH), "pos_k": Out(DECIM_WIDTH),
            # control (registers)
            "operate": In(1), "track": In(1), "update": In(1),
            "cmd_capture_patch": In(1), "cmd_h_from_ps": In(1), "cmd_start_at_init": In(1),
            "init_x": In(X_WIDTH), "init_y": In(Y_WIDTH), "init_k": In(DECIM_WIDTH),
            "psr_threshold": In(p.psr_width),
            "coast_threshold": In(p.psr_width), "coast_rate": In(COAST_RATE_WIDTH),
            "scale_step": In(SCALE_STEP_WIDTH), "scale_limit": In(SCALE_LIMIT_WIDTH),
            "scale_margin": In(SCALE_MARGIN_WIDTH),
            "box_w": In(BOX_SIZE_WIDTH), "box_h": In(BOX_SIZE_WIDTH),
            # status (registers)
            "busy": Out(1), "patch_ready": Out(1), "h_ready": Out(1), "updated": Out(1),
            "coasting": Out(1),
            "vel_x": Out(signed(VELOCITY_WIDTH)), "vel_y": Out(signed(VELOCITY_WIDTH)),
            "peak": Out(signed(p.fft_width)), "psr": Out(p.psr_width), "cycles": Out(32),
            "latency": Out(32),
            "size_w": Out(SIZE_WIDTH, init=by_name("BOX_SIZE").field("w").reset << SIZE_FRAC),
            "size_h": Out(SIZE_WIDTH, init=by_name("BOX_SIZE").field("h").reset << SIZE_FRAC),
            "scale_z": Out(p.scale_frac + 2, init=scale_one(p)), "scale_n": Out(signed(8)),
            "ev_frame_done": Out(1), "ev_position": Out(1), "ev_patch_done": Out(1),
            "ev_h_done": Out(1),
            "ev_fft_overflow": Out(1), "ev_cmul_overflow": Out(1), "ev_coef_saturated": Out(1),
            "ev_div_by_zero": Out(1), "ev_pre_overflow": Out(1), "ev_overrun": Out(1),
            "ev_fft_framing": Out(1),
            "ev_size_changed": Out(1), "ev_pos_clamped": Out(1), "ev_ps_write_refused": Out(1),
            "ev_error": Out(1),
            # PS BRAM ports: the stores' own, passed through
            "bram_coef": self.coef.signature.members["bram"],
            "bram_patch": self.patch.signature.members["bram"],
        })

    def elaborate(self, platform):
        m = Module()
        p = self.params
        W, H = p.win_w, p.win_h
        m.submodules.reader = rd = self.reader
        m.submodules.pre = pre = self.pre
        m.submodules.fft = fft = self.fft
        m.submodules.cmul = cm = self.cmul
        m.submodules.peak = pk = self.peakunit
        m.submodules.upd = up = self.upd
        m.submodules.coef = cs = self.coef
        m.submodules.patch = ps = self.patch

        # -- PS ports ---------------------------------------------------------
        wiring.connect(m, wiring.flipped(self.bram_coef), cs.bram)
        wiring.connect(m, wiring.flipped(self.bram_patch), ps.bram)

        # -- big-window buffer: written by the front end, read by the reader;
        #    one grey pixel a word, in four banks by (row, col) parity so that
        #    the reader fetches the 4 corners of a bilinear sample at once --
        col_in, row_in = self.big.payload.col, self.big.payload.row
        m.d.comb += self.big.ready.eq(1)
        for b in range(4):
            bank = Memory(shape=p.grey_bits, depth=p.big_w * p.big_h // 4, init=[],
                          attrs=ram_attrs("big_window"))
            m.submodules[f"big{b}"] = bank
            bw = bank.write_port()
            br = bank.read_port()
            m.d.comb += [
                bw.addr.eq(Cat(col_in[1:], row_in[1:])),
                bw.data.eq(self.big.payload.grey),
                bw.en.eq(self.big.valid & (col_in[0] == (b & 1)) & (row_in[0] == (b >> 1))),
                br.addr.eq(getattr(rd, f"mem_addr{b}")), br.en.eq(rd.mem_en),
                getattr(rd, f"mem_data{b}").eq(br.data),
            ]

        # -- position and the frame it belongs to -----------------------------
        pos_x = Signal(signed(COORD))
        pos_y = Signal(signed(COORD))
        cap_x = Signal(signed(COORD))    # position the captured big window is centred on
        cap_y = Signal(signed(COORD))
        pos_k = Signal(DECIM_WIDTH)      # log2 of the sampling step (cells of 2^k pixels)
        cap_k = Signal(DECIM_WIDTH)
        fw = Signal(FW_WIDTH)
        fh = Signal(FH_WIDTH)
        m.d.comb += [self.pos_x.eq(pos_x), self.pos_y.eq(pos_y), self.pos_k.eq(pos_k)]
        # the size of the last complete frame (the front end's) is the only
        # one the core can know; a capture is asked for only when it is
        # known (see `want`), so fw and fh are never 0 and no clamp wraps
        with m.If(self.big.valid & self.big.payload.first):
            m.d.sync += [cap_x.eq(pos_x), cap_y.eq(pos_y), cap_k.eq(pos_k),
                         fw.eq(self.frame_w), fh.eq(self.frame_h)]
        idle = Signal()          # the sequencer waits and no frame is waiting for it
        init_pending = Signal()  # start_at_init waits for the core to be idle
        # a step with no whole cell in the frame (rtl/position_model.fit_decim)
        no_cell = Signal()
        m.d.comb += no_cell.eq(((self.frame_w >> pos_k) == 0) | ((self.frame_h >> pos_k) == 0))
        self._position_control(m, pos_x, pos_y, pos_k, no_cell, idle, init_pending)

        # -- stream routing -------------------------------------------------------
        in_sel = Signal()        # FFT input: 0 preprocessor, 1 correlation multiplier
        out_sel = Signal(2)      # FFT output: 0 multiplier, 1 peak, 2 update unit
        OUT_CMUL, OUT_PEAK, OUT_UPD = 0, 1, 2
        wiring.connect(m, rd.o, pre.i)
        with m.If(in_sel):
            wiring.connect(m, cm.o, fft.i)
        with m.Else():
            wiring.connect(m, pre.o, fft.i)
        with m.Switch(out_sel):
            with m.Case(OUT_CMUL):
                wiring.connect(m, fft.o, cm.i)
            with m.Case(OUT_PEAK):
                wiring.connect(m, fft.o, pk.i)
            with m.Case(OUT_UPD):
                wiring.connect(m, fft.o, up.i)
        m.d.comb += [fft.aux_addr.eq(pk.aux_addr), fft.aux_en.eq(pk.aux_en),
                     pk.aux_data.eq(fft.aux_data),
                     # the inverse transform (from the multiplier) feeds the
                     # peak search, which is always ready, in column order
                     fft.cols_out.eq(in_sel)]

        # coefficient store PL port: the multiplier reads Hc, the update unit owns the rest
        m.d.comb += [
            cs.pl_addr.eq(Mux(up.busy, up.addr, cm.h_addr)),
            cm.h_re.eq(cs.pl_rd_h_re), cm.h_im.eq(cs.pl_rd_h_im),
            up.rd_a_re.eq(cs.pl_rd_a_re), up.rd_a_im.eq(cs.pl_rd_a_im), up.rd_b.eq(cs.pl_rd_b),
            cs.pl_wd_a_re.eq(up.wd_a_re), cs.pl_wd_a_im.eq(up.wd_a_im), cs.pl_wd_b.eq(up.wd_b),
            cs.pl_wd_h_re.eq(up.wd_h_re), cs.pl_wd_h_im.eq(up.wd_h_im),
            cs.pl_we_a_re.eq(up.we_ab), cs.pl_we_a_im.eq(up.we_ab), cs.pl_we_b.eq(up.we_ab),
            cs.pl_we_h_re.eq(up.we_h), cs.pl_we_h_im.eq(up.we_h),
        ]

        # -- sequencer ----------------------------------------------------------
        patch_pending = Signal()
        h_pending = Signal()     # h_from_ps waits for the core to be idle
        captured = Signal()      # a complete big window waits for processing
        # early start (docs/core.md, "Position latency"): the tracking passes
        # begin once the big-window rows they read have arrived; the update
        # waits for the rest of the big window
        win_ready = Signal()     # this capture's tracking rows have arrived
        inflight = Signal()      # the frame in processing is still arriving
        big_in = Signal()        # the frame in processing has arrived whole
        big_cut = Signal()       # ... or was cut short (big_abort): no update
        new_x = Signal(signed(COORD))
        new_y = Signal(signed(COORD))
        z_upd = Signal.like(self.scale_z)    # the scale the update reads the window at
        cyc = Signal(32)
        counting = Signal()
        do_update = Signal()

        with m.If(self.cmd_capture_patch):
            m.d.sync += [patch_pending.eq(1), self.patch_ready.eq(0)]
        self._tracking_rows(m, row_in, win_ready, inflight)
        # a whole or cut frame not started early is no early start any more
        with m.If(self.big_done):
            with m.If(inflight):
                m.d.sync += [big_in.eq(1), inflight.eq(0)]
            with m.Else():
                m.d.sync += [captured.eq(1), win_ready.eq(0)]
        with m.If(self.big_abort):
            with m.If(inflight):
                m.d.sync += [big_cut.eq(1), inflight.eq(0)]
            with m.Else():
                m.d.sync += win_ready.eq(0)
        waiting = Signal()       # for the rest of the big window: not processing
        with m.If(counting & ~waiting):
            m.d.sync += cyc.eq(cyc + 1)
        since_win = self._latency_counter(m)

        # the reader and the big window work on cells of 2^cap_k pixels
        # (rtl/stream/decim_model.py): centres are the cells of the
        # full-resolution positions, the frame has fw >> k whole cells; a
        # window is read at the scale z (rtl/scale_model.py)
        one = scale_one(p)

        def start_reader(cx, cy, z, patch=0):
            m.d.comb += [rd.start.eq(1), rd.cx.eq(cx >> cap_k), rd.cy.eq(cy >> cap_k),
                         rd.bx.eq((cap_x >> cap_k) - W), rd.by.eq((cap_y >> cap_k) - H),
                         rd.fw.eq(fw >> cap_k), rd.fh.eq(fh >> cap_k), rd.patch.eq(patch),
                         rd.z.eq(z)]

        patch_idx = Signal(range(p.patch_w * p.patch_h))
        fft_in_last = fft.i.valid & fft.i.ready & fft.i.payload.last
        fft_out_last = fft.o.valid & fft.o.ready & fft.o.payload.last

        sc = self._scale_search(m, cap_k)
        best = sc["best"]
        thr_ok = (self.psr_threshold == 0) | (best["psr"] >= self.psr_threshold)
        mul_x, mul_y = sc["mul_x"], sc["mul_y"]
        peak_x = self._new_coordinate(m, "peak_x", cap_x, cap_k, mul_x.p)
        peak_y = self._new_coordinate(m, "peak_y", cap_y, cap_k, mul_y.p)
        # occlusion hold: below COAST_THRESHOLD the window coasts at the
        # smoothed velocity and the filter is left alone
        coast = Signal()
        m.d.comb += coast.eq((self.coast_threshold != 0) & (best["psr"] < self.coast_threshold))
        f = p.subpix_frac
        coast_x = cap_x + ((self.vel_x + (1 << (f - 1))) >> f)
        coast_y = cap_y + ((self.vel_y + (1 << (f - 1))) >> f)
        coasting = Signal()      # this frame coasts (set with new_x/new_y)
        more = Signal()          # scale candidates follow the centre pass
        # the scale the update reads and the frame ends at: the winner's when
        # the centre's peak moved the window, else the current one
        scaled = Signal()
        scaled_r = Signal()      # ... latched with z_upd for the frame's end
        z_new = Signal.like(self.scale_z)
        m.d.comb += [scaled.eq(self.track & ~coasting),
                     z_new.eq(Mux(scaled, best["z"], self.scale_z))]

        def scale_end():
            """After the last pass: the update, if any, reads its window at
            the winner's scale (a frame that tracked its peak)."""
            m.d.sync += [z_upd.eq(z_new), scaled_r.eq(scaled)]
            with m.If(do_update):
                m.next = "U_BIG"
            with m.Else():
                m.next = "FINISH"

        vel_x_next = self._velocity(m, "vel_x", self.vel_x, new_x - cap_x)
        vel_y_next = self._velocity(m, "vel_y", self.vel_y, new_y - cap_y)

        with m.FSM(name="seq") as seq:
            with m.State("IDLE"):
                with m.If(captured & patch_pending):
                    start_reader(cap_x, cap_y, one, patch=1)
                    m.d.sync += [patch_idx.eq(0), captured.eq(0), patch_pending.eq(0)]
                    m.next = "P_COPY"
                with m.Elif((captured | (win_ready & ~patch_pending)) & self.operate):
                    start_reader(cap_x, cap_y, self.scale_z)
                    m.d.comb += sc["start"].eq(1)
                    whole = captured | self.big_done
                    m.d.sync += [in_sel.eq(0), out_sel.eq(OUT_CMUL), captured.eq(0), cyc.eq(0),
                                 counting.eq(1), win_ready.eq(0), big_in.eq(whole),
                                 inflight.eq(~whole), big_cut.eq(0)]
                    m.next = "T_READ2"
                with m.Elif(captured):
                    m.d.sync += captured.eq(0)     # nothing to do with this frame
                with m.Elif(h_pending):
                    m.d.comb += up.start_derive.eq(1)
                    m.d.sync += h_pending.eq(0)
                    m.next = "DERIVE"
            with m.State("T_READ2"):
                # second pass of the same window; the preprocessor holds it
                # until its statistics are ready
                with m.If(~rd.busy):
                    start_reader(cap_x, cap_y, sc["pass_z"])
                    m.next = "T_WAIT"
            with m.State("T_WAIT"):
                with m.If(fft_in_last & ~in_sel):
                    m.d.sync += in_sel.eq(1)
                with m.If(fft_out_last & (out_sel == OUT_CMUL)):
                    m.d.sync += out_sel.eq(OUT_PEAK)
                with m.If(pk.done):
                    m.d.comb += sc["pass_done"].eq(1)
                    # the next scale, if any, reads the same big window
                    with m.If(sc["next_valid"]):
                        start_reader(cap_x, cap_y, sc["next_z"])
                        m.d.sync += [in_sel.eq(0), out_sel.eq(OUT_CMUL)]
                    # the centre pass gives the position at once; the
                    # candidates after it choose only the scale
                    with m.If(sc["idx"] == 0):
                        m.d.sync += more.eq(sc["next_valid"])
                        m.next = "T_POS"
                    with m.Elif(sc["next_valid"]):
                        m.next = "T_READ2"
                    with m.Else():
                        m.next = "T_SCALE"
            with m.State("T_POS"):
                # the centre's displacement in cells (two shift-and-add
                # multipliers started by the scale search)
                with m.If(mul_x.done):
                    nx = Mux(self.track, Mux(coast, coast_x, peak_x), cap_x)
                    ny = Mux(self.track, Mux(coast, coast_y, peak_y), cap_y)
                    cx = Mux(nx < 0, 0, Mux(nx >= fw, fw - 1, nx))
                    cy = Mux(ny < 0, 0, Mux(ny >= fh, fh - 1, ny))
                    m.d.sync += [new_x.eq(cx), new_y.eq(cy), self.peak.eq(best["peak"]),
                                 self.psr.eq(best["psr"]), coasting.eq(coast),
                                 do_update.eq(self.update & thr_ok & ~coast)]
                    m.next = "PUBLISH"
            with m.State("PUBLISH"):
                # the position, with its own interrupt, before the update:
                # the gate decides only the update (docs/core.md, "Position
                # latency")
                m.d.sync += [pos_x.eq(new_x), pos_y.eq(new_y), self.coasting.eq(coasting),
                             self.latency.eq(since_win)]
                with m.If(self.track & ~coasting):
                    m.d.sync += [self.vel_x.eq(vel_x_next), self.vel_y.eq(vel_y_next)]
                m.d.comb += self.ev_position.eq(1)
                with m.If(more):
                    m.next = "T_READ2"
                with m.Else():
                    scale_end()
            with m.State("T_SCALE"):
                scale_end()
            with m.State("U_BIG"):
                # the update window may lie anywhere in the big window
                m.d.comb += waiting.eq(~big_in)
                with m.If(big_in):
                    m.d.sync += [in_sel.eq(0), out_sel.eq(OUT_UPD)]
                    m.d.comb += up.start_update.eq(1)
                    start_reader(new_x, new_y, z_upd)
                    m.next = "U_READ2"
                with m.Elif(big_cut):
                    m.d.sync += do_update.eq(0)
                    m.next = "FINISH"
            with m.State("U_READ2"):
                with m.If(~rd.busy):
                    start_reader(new_x, new_y, z_upd)
                    m.next = "U_WAIT"
            with m.State("U_WAIT"):
                with m.If(up.done):
                    m.next = "FINISH"
            with m.State("P_COPY"):
                # the reader's pixels go to the patch store in order, not
                # to the preprocessor
                m.d.comb += [pre.i.valid.eq(0), rd.o.ready.eq(1),
                             ps.pl_we.eq(rd.o.valid), ps.pl_addr.eq(patch_idx),
                             ps.pl_data.eq(rd.o.payload.grey)]
                with m.If(rd.o.valid):
                    m.d.sync += patch_idx.eq(patch_idx + 1)
                with m.If(rd.o.valid & rd.o.payload.last):
                    m.d.sync += self.patch_ready.eq(1)
                    m.d.comb += self.ev_patch_done.eq(1)
                    m.next = "IDLE"
            with m.State("DERIVE"):
                with m.If(up.done):
                    m.d.sync += self.h_ready.eq(1)
                    m.d.comb += self.ev_h_done.eq(1)
                    m.next = "IDLE"
            with m.State("FINISH"):
                # the scale, the step and SIZE change with frame_done, so
                # that the overlay draws a box of one frame's result
                with m.If(scaled_r):
                    self._scale_step_taken(m, sc)
                self._renormalise(m, z_upd, cap_k, pos_k)
                m.d.sync += [self.updated.eq(do_update), self.cycles.eq(cyc), counting.eq(0)]
                m.d.comb += self.ev_frame_done.eq(1)
                m.next = "IDLE"
        # what the step table reads in simulation (sim/steps.py); drives nothing
        self.probe = {"state": seq.state, "encoding": dict(seq.encoding), "in_sel": in_sel,
                      "out_sel": out_sel, "waiting": waiting}
        # a command sent while busy is kept (set after the FSM: a new one
        # wins over the start of the previous one in the same clock)
        with m.If(self.cmd_h_from_ps):
            m.d.sync += [h_pending.eq(1), self.h_ready.eq(0)]
        # a capture needs a known frame size (the clamps) and a position in
        # that frame (else the front end has no pixel to send)
        want = Signal()
        m.d.comb += [
            idle.eq(seq.ongoing("IDLE") & ~captured),
            self.busy.eq(~idle | init_pending | h_pending),
            want.eq((self.operate | patch_pending) & self.in_sync & (self.frame_w != 0)
                    & (self.frame_h != 0) & (pos_x < self.frame_w) & (pos_y < self.frame_h)
                    & ~no_cell),
            self.capture.eq(~self.busy & want),
        ]
        self._overrun(m, want)
        m.d.comb += [self.ev_ps_write_refused.eq(cs.ps_refused), cs.ps_block.eq(self.busy),
                     self.ev_error.eq(self.ev_size_changed | self.ev_pos_clamped
                                      | self.ev_ps_write_refused)]

        m.d.comb += [
            self.ev_fft_overflow.eq(fft.overflow),
            self.ev_fft_framing.eq(fft.framing_error),
            self.ev_cmul_overflow.eq(cm.overflow),
            self.ev_coef_saturated.eq(up.coef_saturated),
            self.ev_div_by_zero.eq(up.div_by_zero),
            self.ev_pre_overflow.eq(pre.overflow),
            # the FFT's flags are sticky; they have set the status register by
            # the end of the frame, so clear them for the next one
            fft.clear.eq(seq.ongoing("FINISH")),
        ]
        return m

    def _new_coordinate(self, m, name, c, k, prod):
        """The new full-resolution coordinate from ``prod = ((d << F) + sub)
        * z``, the centre pass's peak in Q.(F + scale_frac) cells, from the
        cell of ``c`` at step ``2^k``, before the frame clamp
        (:func:`rtl.scale_model.scaled_coordinate`)."""
        p = self.params
        f, zf = p.subpix_frac, p.scale_frac
        tc = Signal(signed(len(prod) - zf + 1), name=f"{name}_tc")   # Q.f cells
        t = Signal(signed(COORD + f + 2), name=f"{name}_t")          # Q.f full-resolution pixels
        v = Signal(signed(COORD + 1), name=name)
        # the cell's middle (2^k - 1) / 2 in Q.f is (2^k - 1) << (f - 1)
        last = Signal(COORD, name=f"{name}_last")    # 2^k - 1
        m.d.comb += [
            tc.eq((prod + (1 << (zf - 1))) >> zf),
            t.eq(tc << k),
            last.eq((Const(1, COORD) << k) - 1),
            v.eq(((c >> k) << k) + ((t + (last << (f - 1)) + (1 << (f - 1))) >> f)),
        ]
        return v

    def _tracking_rows(self, m, row, win_ready, inflight):
        """``win_ready`` once the big-window rows the tracking passes read
        have arrived: every sample of a pass at ``z <= ONE * (1 + step)``
        lies within ``H/2 * (1 + step)`` cell rows of the centre (big row
        ``H``), its bilinear neighbour one row further, so rows up to
        ``3H/2 + (H * step >> (STEP_FRAC + 1))`` suffice: the first cell of
        a later row starts the frame. A frame whose big window ends above
        that row starts at ``big_done``. Cleared at every capture's first
        cell; the rows after it of a frame already started (``inflight``)
        leave it alone."""
        H = self.params.win_h
        last = Signal(range(2 * H + 1), name="track_rows_last")
        m.d.comb += last.eq(3 * H // 2 + ((H * self.scale_step) >> (SCALE_STEP_FRAC + 1)))
        with m.If(self.big.valid):
            with m.If(self.big.payload.first):
                m.d.sync += win_ready.eq(0)
            with m.Elif((row > last) & ~inflight):
                m.d.sync += win_ready.eq(1)

    def _latency_counter(self, m):
        """Clocks since the captured frame's last tracking-window pixel
        entered ``s_axis_video``, as LATENCY reads it when latched at the
        position interrupt's set (saturating).

        ``win_seen`` is high :data:`~rtl.stream.frontend.WIN_SEEN_DELAY`
        clocks after that pixel's transfer clock (nothing stalls while the
        window streams in: the core is idle then). The count is latched in
        PUBLISH, whose clock edge sets IRQ_STATUS.position: the start value
        makes LATENCY the number of clock edges from the pixel's transfer to
        that one. Only a captured frame's window pixels raise
        ``win_seen``, and the core captures no frame while it is busy, so
        the last one before the publish is that frame's."""
        top = (1 << len(self.latency)) - 1
        cnt = Signal(len(self.latency), init=top, name="since_win")
        with m.If(self.win_seen):
            m.d.sync += cnt.eq(WIN_SEEN_DELAY + 1)
        with m.Elif(cnt != top):
            m.d.sync += cnt.eq(cnt + 1)
        return cnt

    def _scale_search(self, m, k):
        """The passes of a frame and their winner (:mod:`rtl.scale_model`).

        ``start`` (the centre pass begins) starts three shift-and-add
        products by SCALE.step (of z and of the two SIZE axes; 9 clocks, long
        before the centre pass ends). At each ``pass_done`` (the peak unit's
        result) the pass is kept if it wins, and ``next_valid``/``next_z``
        say which scale runs next; after the centre pass (``idx`` 0) two
        more products (its displacement times its z, ``mul_x``/``mul_y``)
        start: the centre moves the position, the winner sets the scale.
        """
        p = self.params
        pk = self.peakunit
        one = scale_one(p)
        zw = len(self.scale_z)
        r = {"start": Signal(name="sc_start"), "pass_done": Signal(name="sc_pass_done"),
             "next_valid": Signal(name="sc_next_valid"), "next_z": Signal(zw, name="sc_next_z"),
             "pass_z": Signal(zw, name="sc_pass_z")}
        m.submodules.mul_z = mz = SeqMultiplier(zw, SCALE_STEP_WIDTH)
        m.submodules.mul_w = mw = SeqMultiplier(SIZE_WIDTH, SCALE_STEP_WIDTH)
        m.submodules.mul_h = mh = SeqMultiplier(SIZE_WIDTH, SCALE_STEP_WIDTH)
        for mul, a in ((mz, self.scale_z), (mw, self.size_w), (mh, self.size_h)):
            m.d.comb += [mul.start.eq(r["start"]), mul.a.eq(a), mul.b.eq(self.scale_step)]
        r["dz"], r["dw"], r["dh"] = (mul.p >> SCALE_STEP_FRAC for mul in (mz, mw, mh))
        z_dn = Signal(zw, name="z_dn")
        z_up = Signal(zw + 1, name="z_up")
        m.d.comb += [z_dn.eq(self.scale_z - r["dz"]), z_up.eq(self.scale_z + r["dz"])]
        n, lim = self.scale_n, self.scale_limit
        dmax = p.decim_max
        ok_dn = Signal(name="scale_ok_dn")
        ok_up = Signal(name="scale_ok_up")
        m.d.comb += [
            ok_dn.eq((self.scale_step != 0) & (n - 1 >= -lim) & (n - 1 <= lim)
                     & ((k > 0) | (z_dn >= one >> 2))),
            ok_up.eq((self.scale_step != 0) & (n + 1 >= -lim) & (n + 1 <= lim)
                     & ((k < dmax) | (z_up <= one))),
        ]
        # the pass running (0 the current scale, 1 down, 2 up) and the winner
        # so far (its peak and PSR are the centre's when the position is
        # taken, right after the centre pass)
        idx = Signal(2, name="sc_idx")
        best = {"peak": Signal.like(pk.peak, name="best_peak"),
                "psr": Signal.like(pk.psr, name="best_psr"),
                "z": Signal(zw, name="best_z"), "idx": Signal(2, name="best_idx")}
        r["best"] = best
        bar = Signal(p.psr_width + 1, name="sc_bar")
        margin = self.scale_margin << (p.psr_frac - SCALE_MARGIN_FRAC)
        win = Signal(name="sc_win")
        m.d.comb += win.eq((idx == 0) | (pk.psr > bar))
        with m.If(r["start"]):
            m.d.sync += [idx.eq(0), r["pass_z"].eq(self.scale_z)]
        with m.If(idx == 0):
            m.d.comb += [r["next_valid"].eq(ok_dn | ok_up),
                         r["next_z"].eq(Mux(ok_dn, z_dn, z_up))]
        with m.Elif(idx == 1):
            m.d.comb += [r["next_valid"].eq(ok_up), r["next_z"].eq(z_up)]
        r["idx"] = idx
        f = p.subpix_frac
        m.submodules.mul_x = mx = SeqMultiplier(COORD + f + 1, zw + 1, signed=True)
        m.submodules.mul_y = my = SeqMultiplier(COORD + f + 1, zw + 1, signed=True)
        r["mul_x"], r["mul_y"] = mx, my
        with m.If(r["pass_done"]):
            with m.If(win):
                m.d.sync += [best["peak"].eq(pk.peak), best["psr"].eq(pk.psr), best["z"].eq(r["pass_z"]),
                             best["idx"].eq(idx),
                             bar.eq(Mux(idx == 0, pk.psr + margin, pk.psr))]
            with m.If(r["next_valid"]):
                m.d.sync += [idx.eq(Mux((idx == 0) & ok_dn, 1, 2)), r["pass_z"].eq(r["next_z"])]
            with m.If(idx == 0):
                m.d.comb += [mx.start.eq(1), my.start.eq(1)]
        m.d.comb += [mx.a.eq((pk.dx << f) + pk.sub_x), mx.b.eq(r["pass_z"]),
                     my.a.eq((pk.dy << f) + pk.sub_y), my.b.eq(r["pass_z"])]
        return r

    def _scale_step_taken(self, m, sc):
        """A frame that tracked its peak: the winner's step counts in
        SCALE_STATE.n and scales SIZE (saturated)."""
        top = (1 << SIZE_WIDTH) - 1
        idx = sc["best"]["idx"]
        with m.If(idx == 1):
            m.d.sync += [self.scale_n.eq(self.scale_n - 1),
                         self.size_w.eq(Mux(self.size_w < sc["dw"], 0, self.size_w - sc["dw"])),
                         self.size_h.eq(Mux(self.size_h < sc["dh"], 0, self.size_h - sc["dh"]))]
        with m.Elif(idx == 2):
            w = self.size_w + sc["dw"]
            h = self.size_h + sc["dh"]
            m.d.sync += [self.scale_n.eq(self.scale_n + 1),
                         self.size_w.eq(Mux(w > top, top, w)), self.size_h.eq(Mux(h > top, top, h))]

    def _renormalise(self, m, z, k, pos_k):
        """The scale back into (ONE/2, ONE] by the sampling step
        (:func:`rtl.scale_model.renormalise`)."""
        one = scale_one(self.params)
        with m.If((z > one) & (k < self.params.decim_max)):
            m.d.sync += [self.scale_z.eq(z >> 1), pos_k.eq(k + 1)]
        with m.Elif((z < (one >> 1)) & (k > 0)):
            m.d.sync += [self.scale_z.eq(z << 1), pos_k.eq(k - 1)]
        with m.Else():
            m.d.sync += self.scale_z.eq(z)

    def _velocity(self, m, name, v, moved):
        """The smoothed velocity after a frame that moved ``moved`` pixels,
        saturated (:func:`rtl.position_model.velocity_update`)."""
        f = self.params.subpix_frac
        e = Signal(signed(COORD + f + 2), name=f"{name}_err")
        nv = Signal(signed(COORD + f + 3 + COAST_RATE_WIDTH), name=f"{name}_next")
        top = (1 << (VELOCITY_WIDTH - 1)) - 1
        m.d.comb += [e.eq((moved << f) - v),
                     nv.eq(v + ((e * self.coast_rate) >> COAST_RATE_WIDTH))]
        return Mux(nv > top, top, Mux(nv < -top - 1, -top - 1, nv))

    def _position_control(self, m, pos_x, pos_y, pos_k, no_cell, idle, init_pending):
        """start_at_init (kept until idle), the clamp of the position and
        of the sampling step into the frame while idle, and the frame size
        change event."""
        fw, fh = self.frame_w, self.frame_h
        known = (fw != 0) & (fh != 0)
        # a step with no whole cell in the frame is lowered, one a clock
        with m.If(idle & ~init_pending & known & ((pos_x >= fw) | (pos_y >= fh) | no_cell)):
            # INIT_POS outside the frame, or a position from a larger frame
            m.d.sync += [pos_x.eq(Mux(pos_x >= fw, fw - 1, pos_x)),
                         pos_y.eq(Mux(pos_y >= fh, fh - 1, pos_y))]
            with m.If(no_cell):
                m.d.sync += pos_k.eq(pos_k - 1)
            m.d.comb += self.ev_pos_clamped.eq(1)
        with m.If(idle & init_pending):
            dmax = self.params.decim_max
            m.d.sync += [pos_x.eq(self.init_x), pos_y.eq(self.init_y), init_pending.eq(0),
                         self.vel_x.eq(0), self.vel_y.eq(0),
                         pos_k.eq(Mux(self.init_k > dmax, dmax, self.init_k)),
                         self.scale_z.eq(scale_one(self.params)), self.scale_n.eq(0),
                         self.size_w.eq(self.box_w << SIZE_FRAC),
                         self.size_h.eq(self.box_h << SIZE_FRAC)]
        # with the scale search off SIZE is BOX_SIZE
        with m.If(self.scale_step == 0):
            m.d.sync += [self.size_w.eq(self.box_w << SIZE_FRAC),
                         self.size_h.eq(self.box_h << SIZE_FRAC)]
        with m.If(self.cmd_start_at_init):
            m.d.sync += init_pending.eq(1)
        last_w = Signal.like(fw)
        last_h = Signal.like(fh)
        with m.If(known):
            m.d.sync += [last_w.eq(fw), last_h.eq(fh)]
        m.d.comb += self.ev_size_changed.eq(known & (last_w != 0)
                                            & ((fw != last_w) | (fh != last_h)))

    def _overrun(self, m, want):
        """``ev_overrun`` at a start of frame: the frame before went by
        without a capture (nor an abort) although the core wanted one and
        was busy at some time it could have been taken. A frame of unknown
        size, or one the core did not want, is never an overrun."""
        frame_captured = Signal()
        frame_aborted = Signal()
        blocked = Signal()
        with m.If(self.big_done):
            m.d.sync += frame_captured.eq(1)
        with m.If(self.big_abort):
            m.d.sync += frame_aborted.eq(1)
        with m.If(want & self.busy):
            m.d.sync += blocked.eq(1)
        with m.If(self.sof):
            m.d.sync += [frame_captured.eq(0), frame_aborted.eq(0), blocked.eq(0)]
        m.d.comb += self.ev_overrun.eq(self.sof & blocked & ~frame_captured & ~frame_aborted)
