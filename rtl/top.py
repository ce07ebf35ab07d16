# SPDX-License-Identifier: BSD-2-Clause
"""``mosse_tracker``: the PL design of the ZCU104, front end + core +
registers, with flat port names so that Vivado's IP packager infers every
interface:

* ``aclk``, ``aresetn`` (active low, synchronous);
* ``s_axis_video_*`` / ``m_axis_video_*``: AXI4-Stream video, 4 ppc RGB888
  (UG934 component order), ``tuser`` = start of frame, ``tlast`` = end of
  line;
* ``s_axi_ctrl_*``: AXI4-Lite control and status (``rtl/spec/regmap.py``);
* ``bram_patch_*`` (PATCH TO PS) and ``bram_coef_*`` (H FROM PS): Xilinx
  ``BRAM_PORTB`` ports for AXI BRAM Controllers, each in its own clock
  domain (``*_clk``);
* ``irq``: level, high while any cause in ``IRQ_STATUS`` is set and enabled
  in ``IRQ_ENABLE`` (write 1 to ``IRQ_STATUS`` to clear).

After reset, with ``CONTROL.box_en`` clear, the output video is a bit-exact
copy of the input. ``COMMAND.soft_reset`` resets the tracking state only
(the core and the front end's capture) and never touches the video
(``docs/stream.md``, "Reset").
"""

from amaranth import Cat, ClockDomain, Module, Mux, Signal
from amaranth.hdl import ResetInserter
from amaranth.lib import wiring
from amaranth.lib.wiring import In, Out

from .axil_regs import AxiLiteRegs, config_constants
from .core import TrackerCore
from .interfaces import BramPortSignature, connect_flat, flat_members
from .spec.params import BOX_SIZE_WIDTH, BUILD_MAX_HEIGHT, BUILD_MAX_WIDTH, FixedParams
from .spec.regmap import FRAMING_ERRORS, SIZE_FRAC, SIZE_WIDTH, by_name, registers
from .stream.frontend import VideoFrontEnd

__all__ = ["MosseTracker"]

#: The flat Vivado names of the interfaces: prefix -> (sub-component, its interface).
_EDGE = {
    "s_axis_video_": ("frontend", "s_axis_video"),
    "m_axis_video_": ("frontend", "m_axis_video"),
    "s_axi_ctrl_": ("regs", "s_axi"),
}
#: The PS's BRAM ports ``bram_<name>_*``: the core's ``bram_<name>``, in front of
#: its store ``core.<name>``.
_BRAMS = ("patch", "coef")


class MosseTracker(wiring.Component):
    """The whole PL tracker.

    Parameters
    ----------
    params : FixedParams
    max_width, max_height : int
        Largest frame the front end accepts (elaboration-time).

    The register file resets to the parameters (``GREY_WEIGHTS`` to
    ``params.grey_weights``, see :func:`rtl.spec.regmap.registers`), so that
    the gateware after reset computes what :class:`sim.model.FixedTracker`
    with the same parameters does. ``params.grey_bits`` sets the grey width
    of the front end, the big-window buffer, the log LUT and the patch BRAM
    together (its layout: ``rtl/spec/layout.py``).
    """

    def __init__(self, params=None, *, max_width=BUILD_MAX_WIDTH, max_height=BUILD_MAX_HEIGHT):
        self.params = p = params or FixedParams()
        if not isinstance(p, FixedParams):
            raise TypeError(f"params must be FixedParams, got {type(p).__name__}")
        self.frontend = VideoFrontEnd(max_width=max_width, max_height=max_height,
                                      win_w=p.win_w, win_h=p.win_h, grey_bits=p.grey_bits,
                                      decim_max=p.decim_max)
        self.core = TrackerCore(p)
        self.regs = AxiLiteRegs(registers(p), constants=config_constants(p))
        # the edge interfaces are the sub-components' own, flattened to
        # Vivado's names; the BRAM ports decode their aperture only and add
        # the clock of their domain
        sig = {"aclk": In(1), "aresetn": In(1)}
        for prefix, (sub, iface) in _EDGE.items():
            sig.update(flat_members(prefix, getattr(self, sub).signature.members[iface]))
        sig["irq"] = Out(1)
        for b in _BRAMS:
            bits = getattr(self.core, b).address_bits
            sig.update(flat_members(f"bram_{b}_", In(BramPortSignature(bits))))
        super().__init__(sig)

    def elaborate(self, platform):
        m = Module()
        m.domains.sync = sync = ClockDomain("sync", local=True)
        m.domains.coef = coef = ClockDomain("coef", local=True, reset_less=True)
        m.domains.patch = patch = ClockDomain("patch", local=True, reset_less=True)
        m.d.comb += [sync.clk.eq(self.aclk), sync.rst.eq(~self.aresetn),
                     coef.clk.eq(self.bram_coef_clk), patch.clk.eq(self.bram_patch_clk)]

        regs, fe, core = self.regs, self.frontend, self.core
        # COMMAND.soft_reset resets the tracking state only: the whole core,
        # and the front end's capture through its own input. The video path
        # must not be reset (it would lose the beats in flight and drop
        # m_axis_video_tvalid without a handshake), so the front end is not
        # wrapped in a ResetInserter.
        soft = Signal()
        m.d.comb += [soft.eq(regs.command_soft_reset), fe.soft_reset.eq(soft)]
        m.submodules.regs = regs
        m.submodules.frontend = fe
        m.submodules.core = ResetInserter({"sync": soft})(core)
        self._box_gate(m, soft)

        # -- the edge: video, AXI4-Lite, BRAM ports ---------------------------------
        for prefix, (sub, iface) in _EDGE.items():
            connect_flat(m, self, prefix, getattr(getattr(self, sub), iface))
        for b in _BRAMS:
            connect_flat(m, self, f"bram_{b}_", getattr(core, f"bram_{b}"))

        self._frontend_links(m)
        self._register_links(m)
        return m

    def _box_gate(self, m, soft):
        """``_box_ok``: the core's position is one the PS has loaded. A soft
        reset puts the core back to its reset position, which is no target:
        the box stays off from then on (frames already started keep theirs,
        it is latched at their start of frame) until ``start_at_init`` loads
        a position. After the hard reset the box follows ``CONTROL.box_en``
        as before."""
        self._box_ok = ok = Signal(init=1)
        with m.If(self.regs.command_start_at_init):
            m.d.sync += ok.eq(1)
        # the core ignores a start_at_init in its reset clock: so does the box
        with m.If(soft):
            m.d.sync += ok.eq(0)

    def _frontend_links(self, m):
        """The front end's big-window stream and status to the core, its
        controls from the core and the registers."""
        regs, fe, core = self.regs, self.frontend, self.core
        wiring.connect(m, fe.big, core.big)
        m.d.comb += [
            core.big_done.eq(fe.big_done), core.big_abort.eq(fe.big_abort),
            core.frame_w.eq(fe.frame_w), core.frame_h.eq(fe.frame_h),
            core.sof.eq(fe.sof), core.in_sync.eq(fe.in_sync), core.win_seen.eq(fe.win_seen),
            fe.capture.eq(core.capture), fe.pos_x.eq(core.pos_x), fe.pos_y.eq(core.pos_y),
            fe.pos_k.eq(core.pos_k),
            fe.grey_wr.eq(regs.grey_weights_r), fe.grey_wg.eq(regs.grey_weights_g),
            fe.grey_wb.eq(regs.grey_weights_b),
            fe.box_en.eq(regs.control_box_en & self._box_ok),
            fe.box_x.eq(core.pos_x), fe.box_y.eq(core.pos_y),
            fe.box_w.eq(self._box_side(m, "box_w", core.size_w)),
            fe.box_h.eq(self._box_side(m, "box_h", core.size_h)),
            fe.box_thick.eq(regs.box_size_thickness),
            fe.box_colour.eq(Cat(regs.box_colour_b, regs.box_colour_g, regs.box_colour_r)),
            fe.clear_errors.eq(regs.flags_framing_clr),
        ]

    @staticmethod
    def _box_side(m, name, size):
        """A side of the drawn box: SIZE (Q.SIZE_FRAC) rounded to whole
        pixels, saturated to the overlay's width."""
        v = Signal(SIZE_WIDTH - SIZE_FRAC + 1, name=f"{name}_round")
        top = (1 << BOX_SIZE_WIDTH) - 1
        m.d.comb += v.eq((size + (1 << (SIZE_FRAC - 1))) >> SIZE_FRAC)
        return Mux(v > top, top, v)

    def _register_links(self, m):
        """Controls from the registers to the core; status, events and the
        framing error counters into the registers; the interrupt."""
        regs, fe, core = self.regs, self.frontend, self.core
        m.d.comb += [
            core.operate.eq(regs.control_operate), core.track.eq(regs.control_track),
            core.update.eq(regs.control_update),
            core.cmd_capture_patch.eq(regs.command_capture_patch),
            core.cmd_h_from_ps.eq(regs.command_h_from_ps),
            core.cmd_start_at_init.eq(regs.command_start_at_init),
            core.init_x.eq(regs.init_pos_x), core.init_y.eq(regs.init_pos_y),
            core.init_k.eq(regs.init_pos_decim),
            core.psr_threshold.eq(regs.psr_threshold_value),
            core.coast_threshold.eq(regs.coast_threshold_value),
            core.coast_rate.eq(regs.coast_rate),
            core.scale_step.eq(regs.scale_step), core.scale_limit.eq(regs.scale_limit),
            core.scale_margin.eq(regs.scale_margin),
            core.box_w.eq(regs.box_size_w), core.box_h.eq(regs.box_size_h),
            regs.size_w.eq(core.size_w), regs.size_h.eq(core.size_h),
            regs.scale_state_z.eq(core.scale_z), regs.scale_state_n.eq(core.scale_n),
            regs.status_coasting.eq(core.coasting),
            regs.velocity_x.eq(core.vel_x), regs.velocity_y.eq(core.vel_y),
            regs.status_busy.eq(core.busy), regs.status_patch_ready.eq(core.patch_ready),
            regs.status_h_ready.eq(core.h_ready), regs.status_in_sync.eq(fe.in_sync),
            regs.status_updated.eq(core.updated),
            regs.position_x.eq(core.pos_x), regs.position_y.eq(core.pos_y),
            regs.position_decim.eq(core.pos_k),
            regs.frame_count_count.eq(fe.frame_count),
            regs.peak_value.eq(core.peak), regs.psr_value.eq(core.psr),
            regs.cycles_count.eq(core.cycles), regs.latency_count.eq(core.latency),
            regs.frame_size_width.eq(fe.frame_w), regs.frame_size_height.eq(fe.frame_h),
            regs.irq_status_frame_done_set.eq(core.ev_frame_done),
            regs.irq_status_position_set.eq(core.ev_position),
            regs.irq_status_patch_done_set.eq(core.ev_patch_done),
            regs.irq_status_h_done_set.eq(core.ev_h_done),
            regs.flags_fft_overflow_set.eq(core.ev_fft_overflow),
            regs.flags_cmul_overflow_set.eq(core.ev_cmul_overflow),
            regs.flags_coef_saturated_set.eq(core.ev_coef_saturated),
            regs.flags_div_by_zero_set.eq(core.ev_div_by_zero),
            regs.flags_pre_overflow_set.eq(core.ev_pre_overflow),
            regs.flags_overrun_set.eq(core.ev_overrun),
            regs.flags_fft_framing_set.eq(core.ev_fft_framing),
            regs.flags_size_changed_set.eq(core.ev_size_changed),
            regs.flags_pos_clamped_set.eq(core.ev_pos_clamped),
            regs.flags_ps_write_refused_set.eq(core.ev_ps_write_refused),
            regs.irq_status_error_set.eq(core.ev_error),
        ]
        # the framing error counters read in their register fields; one that
        # moves (other than being cleared to 0) sets FLAGS.framing
        moved = []
        for name, (reg, fld) in FRAMING_ERRORS.items():
            c = getattr(fe, f"err_{name}")
            m.d.comb += getattr(regs, regs.port_name(reg, fld)).eq(c)
            c_d = Signal(len(c))
            m.d.sync += c_d.eq(c)
            moved.append((c != c_d) & (c != 0))
        m.d.comb += regs.flags_framing_set.eq(Cat(*moved).any())

        causes = [f.name for f in by_name("IRQ_STATUS").fields]
        irq_set = Cat(*(getattr(regs, f"irq_status_{c}") for c in causes))
        irq_en = Cat(*(getattr(regs, f"irq_enable_{c}") for c in causes))
        m.d.comb += self.irq.eq((irq_set & irq_en).any())
