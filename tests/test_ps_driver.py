# SPDX-License-Identifier: BSD-2-Clause
"""The sans-IO PS driver (sw_ps.driver) on the Python models: the register
file model of rtl.axil_regs, the BRAM models of sw_ps.model_io, and a PL
stand-in built from the bit-exact tracker. The same sequences run on the RTL
in the cocotb system test (sim/cosim/system_tb.py)."""

import numpy as np
import pytest

from rtl.axil_regs import AxiLiteRegs, RegFileModel, config_constants
from rtl.spec import layout
from rtl.spec.params import FixedParams
from sim.model import FixedTracker
from sim.scenes import get_scene
from sw_ps import driver, regs
from sw_ps.init import InitConfig
from sw_ps.model_io import ModelRunner, model_buses
from sw_ps.ops import BramRead, BramWrite, DriverError, FrameResult, RegRead, RegWrite, WaitIrq

P = FixedParams()
CFG = InitConfig(n_samples=4, seed=3)


class ModelPl:
    """The PL as the PS sees it: registers, BRAMs, and commands acted on by a
    :class:`FixedTracker` (the frame to act on is given with :meth:`feed`)."""

    def __init__(self):
        self.regs = RegFileModel(AxiLiteRegs(constants=config_constants()))
        self.pmem, self.cmem, self.brams = model_buses(P)
        self.tracker = FixedTracker(P, init_config=CFG)
        self.capture = None
        self.busy = False
        self.log = []

    # the register bus
    def read32(self, addr):
        # the coefficient BRAM's refusals and busy show in FLAGS and STATUS
        if self.cmem.refused:
            self.regs.set_bits("FLAGS", regs.FLAGS_PS_WRITE_REFUSED)
            self.regs.set_bits("IRQ_STATUS", regs.IRQ_STATUS_ERROR)
            self.cmem.refused = False
        self.regs.inputs["STATUS", "busy"] = int(self.busy)
        resp, word = self.regs.read(addr)
        assert resp == 0, f"SLVERR reading {addr:#x}"
        return word

    def write32(self, addr, value, strb=0xF):
        resp, pulses = self.regs.write(addr, value, strb)
        assert resp == 0, f"SLVERR writing {addr:#x}"
        self.log.append((addr, value))
        if addr == regs.COMMAND:
            self._command(regs.unpack("COMMAND", pulses))

    def _command(self, cmd):
        pos = regs.unpack("INIT_POS", self.regs.state["INIT_POS"])
        if cmd["start_at_init"]:
            self.tracker.start_at(pos["x"], pos["y"])
        if cmd["capture_patch"]:
            self.capture = (pos["x"], pos["y"])     # from the next frame
        if cmd["h_from_ps"]:
            parts = self.cmem.parts
            self.tracker.load_coefficients(parts[layout.PART_A_RE], parts[layout.PART_A_IM],
                                           parts[layout.PART_B])
            parts[layout.PART_H_RE][...] = self.tracker.h_re
            parts[layout.PART_H_IM][...] = self.tracker.h_im
            self.regs.set_bits("IRQ_STATUS", regs.IRQ_STATUS_H_DONE)

    def feed(self, frame):
        """A frame arrives: a pending capture takes the patch from it; with
        CONTROL.operate the tracker processes it."""
        if self.capture is not None:
            self.pmem.load(self.tracker.patch(frame, *self.capture))
            self.capture = None
            self.regs.set_bits("IRQ_STATUS", regs.IRQ_STATUS_PATCH_DONE)
        control = regs.unpack("CONTROL", self.regs.state["CONTROL"])
        if not control["operate"]:
            return
        self.tracker.psr_threshold_q = self.regs.state["PSR_THRESHOLD"]
        r = self.tracker.step(frame)
        inputs = self.regs.inputs
        inputs["POSITION", "x"], inputs["POSITION", "y"] = r.cx, r.cy
        inputs["PEAK", "value"], inputs["PSR", "value"] = r.peak, r.psr
        inputs["STATUS", "updated"] = int(r.updated)
        # the model's frame is done at once: its position and its end together
        self.regs.set_bits("IRQ_STATUS", regs.IRQ_STATUS_POSITION | regs.IRQ_STATUS_FRAME_DONE)


@pytest.fixture(scope="module")
def scene():
    return get_scene("reef_haze", width=320, height=240)


def test_driver_sequences_track_like_the_model(scene):
    """initialise, start_tracking and read_result on the model PL give the
    bit-exact tracker's patch, Hc and results."""
    frames = [scene.frame(k) for k in range(4)]
    ref = FixedTracker(P, init_config=CFG).init(frames[0], scene.box(0))
    pl = ModelPl()
    run = ModelRunner(pl.brams, ctrl=pl).run
    x0, y0 = ref.pos
    patch, coefs = run(driver.initialise(x0, y0, 40, 30, P, CFG),
                       before_wait=lambda op: pl.feed(frames[0]))
    np.testing.assert_array_equal(patch, ref.patch(frames[0], x0, y0))
    back = run(driver.read_coefficients(P))
    for part, want in ((layout.PART_A_RE, ref.a_re), (layout.PART_H_IM, ref.h_im)):
        assert [int(v) for v in back[part].flat] == [int(v) for v in want.flat]
    assert regs.unpack("BOX_SIZE", pl.regs.state["BOX_SIZE"]) == dict(w=40, h=30, thickness=1)
    assert pl.regs.state["IRQ_STATUS"] == 0
    run(driver.start_tracking(driver.psr_threshold_q(0.0, P)))
    for k in range(1, 4):
        # the frame arrives before the position interrupt; frame_done needs no new one
        res = run(driver.read_result(),
                  before_wait=lambda op: op.cause == "position" and pl.feed(frames[k]))
        r = ref.step(frames[k])
        assert isinstance(res, FrameResult)
        assert (res.cx, res.cy, res.peak, res.psr, res.updated) == (r.cx, r.cy, r.peak, r.psr,
                                                                     r.updated)
        assert res.psr_value(P) == r.psr / 2.0 ** P.psr_frac
    assert pl.regs.state["IRQ_STATUS"] == 0


def test_negative_peak_is_sign_extended():
    pl = ModelPl()
    pl.regs.inputs["PEAK", "value"] = -5
    pl.regs.set_bits("IRQ_STATUS", regs.IRQ_STATUS_POSITION | regs.IRQ_STATUS_FRAME_DONE)
    pl.regs.state["IRQ_ENABLE"] = regs.IRQ_ENABLE_POSITION | regs.IRQ_ENABLE_FRAME_DONE
    assert ModelRunner({}, ctrl=pl).run(driver.read_result()).peak == -5
    assert regs.pack("PEAK", dict(value=-5)) == 0xFFFFFFFB


def test_recover_clears_flags_and_interrupts():
    pl = ModelPl()
    pl.regs.state["CONTROL"] = regs.pack("CONTROL", dict(operate=1, track=1, update=1, box_en=1))
    pl.regs.set_bits("FLAGS", regs.FLAGS_OVERRUN | regs.FLAGS_FFT_OVERFLOW)
    pl.regs.set_bits("IRQ_STATUS", regs.IRQ_STATUS_FRAME_DONE)
    flags = ModelRunner({}, ctrl=pl).run(driver.recover())
    assert flags["overrun"] and flags["fft_overflow"] and not flags["framing"]
    assert pl.regs.state["FLAGS"] == 0 and pl.regs.state["IRQ_STATUS"] == 0
    assert regs.unpack("CONTROL", pl.regs.state["CONTROL"]) == dict(operate=0, track=0, update=0,
                                                                     box_en=1)
    assert (regs.COMMAND, regs.COMMAND_SOFT_RESET) in pl.log


def test_missing_interrupt_and_wrong_id_raise():
    pl = ModelPl()
    run = ModelRunner(pl.brams, ctrl=pl).run
    with pytest.raises(DriverError, match="no interrupt .h_done"):
        run(driver.load_h(*[np.zeros((P.win_h, P.half_w), dtype=object)] * 3, P))
    pl.regs.state["IRQ_STATUS"] = 0
    pl.regs.state["IRQ_ENABLE"] = regs.IRQ_ENABLE_PATCH_DONE
    pl.regs.set_bits("IRQ_STATUS", regs.IRQ_STATUS_PATCH_DONE)
    with pytest.raises(DriverError, match="interrupt without h_done"):
        run(driver.expect_irq("h_done"))

    class NoTracker:
        def read32(self, addr):
            return 0

        def write32(self, addr, value, strb=0xF):
            pass

    with pytest.raises(DriverError, match="ID reads 0x00000000"):
        ModelRunner({}, ctrl=NoTracker()).run(driver.check_config(P))
    assert ModelRunner({}, ctrl=pl).run(driver.check_config(P)) == config_constants()["CONFIG"]


def test_check_config_names_a_grey_width_mismatch():
    """A bitstream elaborated for 10-bit grey packs the patch 2 pixels a word:
    a driver built for 8 bits must refuse it, not misread the patch."""
    bitstream = RegFileModel(AxiLiteRegs(constants=config_constants(FixedParams(grey_bits=10))))

    class Bus:
        def read32(self, addr):
            return bitstream.read(addr)[1]

    with pytest.raises(DriverError, match=r"'grey_bits': 10.*'grey_bits': 8"):
        ModelRunner({}, ctrl=Bus()).run(driver.check_config(P))
    assert ModelRunner({}, ctrl=Bus()).run(driver.check_config(FixedParams(grey_bits=10))) \
        == config_constants(FixedParams(grey_bits=10))["CONFIG"]


def test_ops_are_validated():
    with pytest.raises(ValueError, match="no register 'NOPE'"):
        RegRead("NOPE")
    with pytest.raises(ValueError, match="write only"):
        RegRead("COMMAND")
    with pytest.raises(ValueError, match="read only"):
        RegWrite("STATUS", dict(busy=1))
    with pytest.raises(ValueError, match=r"INIT_POS.x=8192 does not fit 13 bits"):
        RegWrite("INIT_POS", dict(x=8192))
    with pytest.raises(KeyError, match="no field 'z'"):
        RegWrite("INIT_POS", dict(z=1))
    with pytest.raises(ValueError, match="port 'x'"):
        BramRead("x", 0)
    with pytest.raises(ValueError, match="word-aligned"):
        BramWrite("coef", 2, 0)
    with pytest.raises(ValueError, match="cause 'nope'"):
        WaitIrq("nope")
    with pytest.raises(ValueError, match="only rw registers"):
        next(driver.modify_reg("FLAGS", framing=1))
    with pytest.raises(TypeError, match="not a driver op"):
        ModelRunner({}).run(iter_of("junk"))
    assert RegWrite("INIT_POS", dict(x=3, y=2)).word == 3 | 2 << regs.INIT_POS_Y_SHIFT


def iter_of(*ops):
    yield from ops


ZERO = [np.zeros((P.win_h, P.half_w), dtype=object)] * 3


def test_load_h_waits_for_idle_and_reports_refused_writes():
    """Defect 5, the driver's side: it writes A and B only while STATUS.busy
    is 0, and a refused write (a race) is an error, not a silent loss."""
    pl = ModelPl()
    run = ModelRunner(pl.brams, ctrl=pl).run
    pl.busy = True
    with pytest.raises(DriverError, match="still busy"):
        run(driver.wait_idle(polls=10))
    assert not any(addr == regs.COMMAND for addr, _ in pl.log), "wrote while busy"
    pl.busy = False
    pl.cmem.busy = True        # the PL turned busy after the driver's check
    with pytest.raises(DriverError, match="refused"):
        run(driver.load_h(*ZERO, P))
    assert pl.regs.state["FLAGS"] == 0, "the flag is cleared once reported"
    assert not any(addr == regs.COMMAND for addr, _ in pl.log), "h_from_ps after a refusal"


def test_error_interrupt_is_reported_and_recovered():
    """An ``error`` interrupt (here pos_clamped) while waiting for another
    cause raises; recover clears the new flags and the error cause, and
    recovery_action says what to do for each flag."""
    pl = ModelPl()
    pl.regs.state["IRQ_ENABLE"] = regs.pack("IRQ_ENABLE", {c: 1 for c in regs.FIELDS["IRQ_ENABLE"]})
    pl.regs.set_bits("FLAGS", regs.FLAGS_POS_CLAMPED | regs.FLAGS_SIZE_CHANGED)
    pl.regs.set_bits("IRQ_STATUS", regs.IRQ_STATUS_ERROR)
    run = ModelRunner({}, ctrl=pl).run
    with pytest.raises(DriverError, match="PL error .'size_changed', 'pos_clamped'. .*recover"):
        run(driver.expect_irq("patch_done"))
    flags = run(driver.recover())
    assert flags["pos_clamped"] and flags["size_changed"] and not flags["ps_write_refused"]
    assert pl.regs.state["FLAGS"] == 0 and pl.regs.state["IRQ_STATUS"] == 0
    assert driver.recovery_action(flags) == "reinitialise"
    assert driver.recovery_action(dict(flags, size_changed=0, pos_clamped=0)) == "continue"
    assert driver.recovery_action({"ps_write_refused": 1, "overrun": 1}) == "reload"
    assert set(driver.RECOVERY) == set(regs.FIELDS["FLAGS"])


def test_model_clamps_init_pos_and_flags_a_size_change(scene):
    """The bit-exact model's control plane: INIT_POS outside the frame is
    clamped (pos_clamped); a new frame size is flagged and the position
    brought into the new frame."""
    t = FixedTracker(P, init_config=CFG, update=False).init(scene.frame(0), scene.box(0))
    assert t.start_at(1000, 48) == (319, 48) and t.flags.pos_clamped
    small = scene.frame(1)[:120, :200]
    t.step(small)
    assert t.flags.size_changed and t.frame_size == (200, 120)
    assert t.pos[0] < 200 and t.pos[1] < 120
