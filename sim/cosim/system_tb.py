# SPDX-License-Identifier: BSD-2-Clause
"""Full-system co-simulation of ``mosse_tracker`` (tb_mosse.v around it).

Synthetic frames stream through the emitted Verilog at
``rtl.spec.timing.PIXELS_PER_CLOCK`` pixels per clock with CTA-861 blanking,
driven by an HDL source that reads raw frame files (Python only writes the
files and wakes once a frame). The PS side is the PS driver itself: every
register and BRAM access is one of the sans-IO sequences of
:mod:`sw_ps.driver`, carried out over AXI by
:class:`sim.cosim.ps_runner.CocotbRunner` (cocotbext-axi masters, the
emulated AXI BRAM Controller onto the ``bram_*`` ports). The bit-exact model
runs alongside and every frame's position, peak and PSR read back over
AXI4-Lite must equal it.

Parameters (``COCOTB_PARAMS``): sequence, frames, width, height, workdir,
seed, check_coefs, psr_threshold, result (path of the JSON written); the
server (:func:`system_server`) takes serve_dir, workdir, width, height.

``MOSSE4K_SKIP_LAST_VIDEO=1`` in the environment (the Icarus case of
cocotb_tests/test_system.py) ends :func:`system_track` at the last frame's
result: that frame's output video is not checked (the result's
``video_checked`` lists the frames whose video was, ``box_errors`` is None
when none was).
"""

import json
import os
import pathlib
import time

import cocotb
import numpy as np
from cocotb.triggers import ClockCycles, Event, FallingEdge, First, RisingEdge, Timer

from rtl.flow.simulators import cocotb_params
from rtl.spec import layout, timing
from rtl.spec.params import FixedParams
from sim.cosim.checks import (BOX_THICKNESS, log_drawn, latency_summary,
                              position_latency, step_record, video_error)
from sim.cosim.checks import h_mismatches as _h_mismatches
from sim.cosim.ps_runner import CocotbRunner
from sim.model import FixedTracker
from sim.scenes import get_scene
from sim.video_io import frame_to_tb_bytes, tb_bytes_to_frame
from sw_ps import driver
from sw_ps.init import InitConfig

P = cocotb_params()
#: PS clocks run after the last AXI transfer before the PS clock is stopped
#: (SystemTB.ps): the masters need one to drop a valid; two for margin.
PS_SETTLE_CLOCKS = 2


class SystemTB:
    def __init__(self, dut):
        self.dut = dut
        self.work = pathlib.Path(P["workdir"])
        self.work.mkdir(parents=True, exist_ok=True)
        self.t_irq = None        # cycle of the last rise of the interrupt line
        dut.aresetn.value = 0
        dut.frame_ready.value = 0
        dut.sink_ready.value = 1
        self.runner = CocotbRunner(dut, dut.ps_clk, dut.aresetn, self.wait_irq,
                                   timing.frame_clocks(P["width"], P["height"]))
        self.queue = []          # frames to stream, in order
        self.queued = Event()
        self.sent = []           # (index into queue, cycle when the file was handed over)
        self.irq_log = []        # (cycle, drawn part) of every result's two interrupts
        self.out_times = []      # (wall seconds, simulated clocks) at each output frame's end

    def push(self, frame):
        self.queue.append(frame)
        self.queued.set()

    async def ps(self, active):
        """Run (or stop) the PS side's clock, between two aclk edges.

        Before stopping it, a few more PS clocks let the AXI masters drop
        their valids: a read returns at its R handshake while ARVALID may
        still be high for a clock, and a clock stopped then leaves the slave
        (on aclk) to take the frozen request again, so every later read
        would return the answer of the one before."""
        if not active:
            await ClockCycles(self.dut.aclk, PS_SETTLE_CLOCKS)
        await FallingEdge(self.dut.aclk)
        self.dut.ps_active.value = int(active)
        await RisingEdge(self.dut.aclk)

    async def reset(self):
        await ClockCycles(self.dut.aclk, 5)
        self.dut.aresetn.value = 1
        await ClockCycles(self.dut.aclk, 5)
        self.t_reset = (time.perf_counter(), self.cycles())

    def cycles(self):
        return int(self.dut.cycles.value)

    async def feeder(self):
        """Hand the next queued frame to the HDL source whenever it asks."""
        n = 0
        while True:
            await RisingEdge(self.dut.need_frame)
            while n >= len(self.queue):
                self.queued.clear()
                await self.queued.wait()
            (self.work / f"in_{n}.bin").write_bytes(frame_to_tb_bytes(self.queue[n]))
            self.sent.append(self.cycles())
            self.dut.frame_ready.value = 1
            await RisingEdge(self.dut.aclk)
            self.dut.frame_ready.value = 0
            n += 1

    async def wait_out(self, n):
        """Wait until output frame n is complete; returns it (RGB)."""
        if int(self.dut.frames_out.value) <= n:
            await self.ps(False)
            while int(self.dut.frames_out.value) <= n:
                await RisingEdge(self.dut.out_done)
                self.out_times.append((time.perf_counter(), self.cycles()))
            await self.ps(True)
        h, w = self.queue[n].shape[:2]
        raw = (self.work / f"out_{n}.bin").read_bytes()
        return tb_bytes_to_frame(raw, w, h)

    async def wait_irq(self, limit_cycles):
        """Wait for irq with the PS clock stopped (no Python on every clock)."""
        await self.ps(False)
        if not int(self.dut.irq.value):
            await First(RisingEdge(self.dut.irq),
                        Timer(limit_cycles * timing.CLOCK_PERIOD_NS, unit="ns"))
        await self.ps(True)
        assert int(self.dut.irq.value), f"no interrupt within {limit_cycles} clocks"
        # the bench records the rise at the edge after it, visible one edge later
        await ClockCycles(self.dut.aclk, 1)
        self.t_irq = int(self.dut.irq_rise_cycle.value)

    def sof_cycle(self, n):
        """Cycle of the start-of-frame transfer of queued frame ``n`` (one of
        the last two started), or None."""
        for cyc, f in (("sof_cycle", "sof_file"), ("sof_cycle_prev", "sof_file_prev")):
            if int(getattr(self.dut, f).value) == n:
                return int(getattr(self.dut, cyc).value)
        return None

    async def read_result(self):
        """The PS's read of a frame's result (after its interrupts); also
        returns the cycle of its position interrupt."""
        res = await self.runner.run(driver.read_position())
        t_pos = self.t_irq
        await self.runner.run(driver.read_done(res))
        log_drawn(self.irq_log, res, t_pos, self.t_irq)
        return res, t_pos


async def ps_initialise(tb, params, frame0, x0, y0, box_w, box_h, init_cfg):
    """Frame 0 through with tracking off (the front end learns the size and
    the output must equal the input), then the PS driver's initialisation
    (:func:`sw_ps.driver.initialise`), whose patch capture takes frame 0
    again. Returns the patch the PS read."""
    tb.push(frame0)
    out0 = await tb.wait_out(0)
    np.testing.assert_array_equal(out0, frame0, err_msg="tracking off: output != input")

    def feed(op):
        if op.cause == "patch_done":
            tb.push(frame0)

    patch, _ = await tb.runner.run(driver.initialise(x0, y0, box_w, box_h, params, init_cfg,
                                                 BOX_THICKNESS), before_wait=feed)
    return patch


async def check_video(tb, frames, checked, init_box):
    """The output of each input frame k in ``checked`` (output frame k + 1)
    equals its input with the box (position and SIZE) latched at the frame's
    start; returns how many differ."""
    errors = 0
    for k in checked:
        msg = video_error(tb, frames, k, init_box, await tb.wait_out(k + 1))
        if msg:
            errors += 1
            tb.dut._log.error("%s", msg)
    return errors


async def track(tb, model, frames, params):
    """Frames 1.. through the RTL and the model; returns the per-frame
    records, each with the position latency the bench measured from the
    input's and the interrupt's cycles (``latency_tb``) beside LATENCY."""
    first = len(tb.queue)    # queue index of frame 1
    for k in range(1, len(frames)):
        tb.push(frames[k])
    steps = []
    fh, fw = frames[0].shape[:2]
    for k in range(1, len(frames)):
        cap, cap_k = model.pos, model.decim
        res, t_pos = await tb.read_result()
        r = model.step(frames[k])
        steps.append(step_record(k, res, r))
        steps[-1]["latency_tb"] = position_latency(tb.sof_cycle(first + k - 1), t_pos, cap,
                                                   cap_k, params, fw, fh)
        ok = steps[-1]["match"]
        scale = 1.0 / params.psr_scale
        tb.dut._log.info("frame %d: RTL (%d, %d) psr %.2f, model (%d, %d) psr %.2f, %d cycles, "
                         "latency %d (bench %s)%s", k, res.cx, res.cy, res.psr * scale, r.cx,
                         r.cy, r.psr * scale, res.cycles, res.latency, steps[-1]["latency_tb"],
                         "" if ok else "  MISMATCH")
    return steps


@cocotb.test()
async def system_track(dut):
    """A sequence through the RTL with the model alongside (``run_system``)."""
    params = FixedParams()
    t_start = time.perf_counter()
    scene = get_scene(P["sequence"], width=P["width"], height=P["height"])
    frames = [scene.frame(k) for k in range(min(P["frames"], len(scene)))]
    tb = SystemTB(dut)
    cocotb.start_soon(tb.feeder())
    await tb.reset()

    # -- the bit-exact model, initialised the way the PS will do it ---------
    init_cfg = InitConfig(seed=P["seed"])
    model = FixedTracker(params, psr_threshold=P.get("psr_threshold", 0.0), init_config=init_cfg,
                         coast_threshold=P.get("coast_threshold", 0.0),
                         scale_step=P.get("scale_step", 0), scale_margin=P.get("scale_margin", 0.0))
    model.init(frames[0], scene.box(0))
    x0, y0 = model.pos
    box_w, box_h = int(round(scene.box(0)[2])), int(round(scene.box(0)[3]))

    patch = await ps_initialise(tb, params, frames[0], x0, y0, box_w, box_h, init_cfg)
    np.testing.assert_array_equal(patch, model.patch(frames[0], x0, y0), err_msg="patch")
    if P.get("check_coefs"):
        h_parts = (layout.PART_H_RE, layout.PART_H_IM)
        got = await tb.runner.run(driver.read_coefficients(params, h_parts))
        assert _h_mismatches(got, model, h_parts) == 0, "Hc after h_from_ps differs"
    await tb.wait_out(1)  # the capture frame leaves unchanged too
    await tb.runner.run(driver.start_tracking(model.psr_threshold_q, **model.scale_registers()))

    steps = await track(tb, model, frames, params)
    mismatches = sum(not st["match"] for st in steps)
    latency = latency_summary(steps)
    # -- A, B and Hc after the last update, read back through the BRAM port
    coef_mismatch = None
    if P.get("check_coefs"):
        got = await tb.runner.run(driver.read_coefficients(params))
        coef_mismatch = _h_mismatches(got, model, driver.COEF_PARTS)
    # The last frame's result comes well before the frame's end: checking its
    # output video means streaming the rest of it (~1.9 M clocks at 4K,
    # minutes on Icarus at about 10 k clocks/s). The Icarus case of
    # test_system.py skips that one check and ends here; the Verilator cases
    # check every frame's video. An unchecked frame is not counted as a
    # pass: it is left out of video_checked, and box_errors is None when no
    # frame's video was checked.
    skip_last = os.environ.get("MOSSE4K_SKIP_LAST_VIDEO") == "1"
    checked = list(range(1, len(frames) - 1 if skip_last else len(frames)))
    if skip_last:
        dut._log.warning("frame %d: output video NOT checked (MOSSE4K_SKIP_LAST_VIDEO=1: the run "
                         "ends at its result); the Verilator cases of "
                         "cocotb_tests/test_system.py check it", len(frames) - 1)
    box_errors = (await check_video(tb, frames, checked, (x0, y0, box_w, box_h))
                  if checked else None)
    stalls = int(dut.stalls.value)
    sink_errors = int(dut.sink_errors.value)
    result = dict(sequence=P["sequence"], width=P["width"], height=P["height"],
                  frames=len(frames), init=[x0, y0], steps=steps, mismatches=mismatches,
                  **latency,
                  video_checked=checked, box_errors=box_errors, stalls=stalls,
                  sink_errors=sink_errors,
                  coef_mismatches=coef_mismatch,
                  # frame 0 streams with Python asleep: the simulator's own speed
                  stream_cycles_per_s=(tb.out_times[0][1] - tb.t_reset[1])
                  / (tb.out_times[0][0] - tb.t_reset[0]),
                  sim_cycles=tb.cycles(), wall_s=time.perf_counter() - t_start)
    pathlib.Path(P["result"]).write_text(json.dumps(result, indent=1))
    assert mismatches == 0, f"{mismatches} frames differ from the model"
    assert latency["latency_errors"] == 0, (
        f"{latency['latency_errors']} frames' LATENCY differs from the bench's measure: "
        f"{[(st['latency'], st['latency_tb']) for st in steps]}")
    assert not coef_mismatch, f"{coef_mismatch} A/B/Hc words differ from the model"
    assert box_errors in (0, None), f"{box_errors} output frames wrong"  # None: none checked
    assert stalls == 0, f"input tready fell for {stalls} clocks with no back-pressure"
    assert sink_errors == 0, f"{sink_errors} framing errors on the output"


def _wait_file(path, stop=None):
    """Block (the simulator with it) until ``path`` exists; ``stop`` ends the wait."""
    while not path.exists():
        if stop is not None and stop.exists():
            return False
        time.sleep(0.005)
    return True


def _write_json(path, obj):
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json.dumps(obj))
    tmp.rename(path)


@cocotb.test()
async def system_server(dut):
    """The RTL as a tracker (sim.cosim.rtl_run.RtlTracker): frames arrive one at a
    time as ``frame_<k>.npy`` in ``serve_dir``; the frame's result goes to
    ``result_<k>.json``; ``done`` ends the run. The simulator stands still
    while it waits for the next frame."""
    d = pathlib.Path(P["serve_dir"])
    params = FixedParams()
    tb = SystemTB(dut)
    cocotb.start_soon(tb.feeder())
    await tb.reset()
    _wait_file(d / "init.json")
    init = json.loads((d / "init.json").read_text())
    frame0 = np.load(d / "frame_0.npy")
    from rtl.stream.window_model import clamp_position
    from sw_ps.frames import box_centre
    x0, y0 = clamp_position(*box_centre(init["box"]), frame0.shape[1], frame0.shape[0])
    bw, bh = int(round(init["box"][2])), int(round(init["box"][3]))
    await ps_initialise(tb, params, frame0, x0, y0, bw, bh, InitConfig(seed=init.get("seed", 0)))
    await tb.wait_out(1)
    await tb.runner.run(driver.start_tracking(
        driver.psr_threshold_q(init.get("psr_threshold", 0.0), params),
        coast_threshold=driver.psr_threshold_q(init.get("coast_threshold", 0.0), params),
        scale_step=init.get("scale_step", 0),
        scale_margin=driver.scale_margin_q(init.get("scale_margin", 0.0))))
    _write_json(d / "ready.json", dict(init=[x0, y0]))
    k = 1
    while _wait_file(d / f"frame_{k}.npy", stop=d / "done"):
        tb.push(np.load(d / f"frame_{k}.npy"))
        res, _ = await tb.read_result()
        _write_json(d / f"result_{k}.json", dict(res.as_dict(), stalls=int(dut.stalls.value)))
        for old in (f"in_{k - 1}.bin", f"out_{k - 1}.bin", f"frame_{k - 1}.npy"):
            (pathlib.Path.cwd() / old).unlink(missing_ok=True)
            (d / old).unlink(missing_ok=True)
        k += 1
