"""Full-system co-simulation of ``mosse_tracker`` (tb_mosse.v around it).

Synthetic frames stream through the emitted Verilog at 4 pixels per clock
with CTA-861 blanking, driven by an HDL source that reads raw frame files
(Python only writes the files and wakes once a frame). The PS model
initialises the filter over real AXI transactions: cocotbext-axi masters
through an emulated AXI BRAM Controller onto the ``bram_*`` ports, control
over ``s_axi_ctrl_*``. The bit-exact model runs alongside and every frame's
position, peak and PSR read back over AXI4-Lite must equal it.

Parameters (``COCOTB_PARAMS``): sequence, frames, width, height, h_total,
v_total, workdir, seed, check_coefs, result (path of the JSON written).
"""

import json
import logging
import pathlib
import time

import cocotb
import numpy as np
from cocotb.triggers import ClockCycles, Event, FallingEdge, First, RisingEdge, Timer
from cocotbext.axi import AxiLiteBus, AxiLiteMaster

from sim.cosim.bram_ctrl import AsyncBus, AxiBramController
from rtl.flow.simulators import cocotb_params
from rtl.spec.params import FixedParams
from rtl.stream.box_model import draw_box
from sim.model import FixedTracker
from sim.scenes import get_scene
from sim.video_io import frame_to_tb_bytes, tb_bytes_to_frame
from rtl.spec import layout
from sw_ps import regs
from sw_ps.init import InitConfig, init_filter, quantise_ab

P = cocotb_params()


class Regs:
    def __init__(self, master):
        self.m = master

    async def read(self, offset):
        return int(await self.m.read_dword(offset))

    async def write(self, offset, value):
        await self.m.write_dword(offset, value)


class SystemTB:
    def __init__(self, dut):
        self.dut = dut
        self.work = pathlib.Path(P["workdir"])
        self.work.mkdir(parents=True, exist_ok=True)
        clk = dut.ps_clk
        dut.ps_active.value = 1
        dut.aresetn.value = 0
        dut.frame_ready.value = 0
        dut.sink_ready.value = 1
        self.ctrl = Regs(AxiLiteMaster(AxiLiteBus.from_prefix(dut, "s_axi_ctrl"), clk, dut.aresetn,
                                       reset_active_level=False))
        self.patch_bus = AsyncBus(AxiLiteMaster(AxiLiteBus.from_prefix(dut, "s_axi_patch"), clk,
                                                dut.aresetn, reset_active_level=False))
        self.coef_bus = AsyncBus(AxiLiteMaster(AxiLiteBus.from_prefix(dut, "s_axi_coef"), clk,
                                               dut.aresetn, reset_active_level=False))
        self.patch_ctl = AxiBramController(dut, "patch", clk, dut.aresetn)
        self.coef_ctl = AxiBramController(dut, "coef", clk, dut.aresetn)
        for obj in (self.ctrl.m, self.patch_bus.master, self.coef_bus.master,
                    self.patch_ctl.slave, self.coef_ctl.slave):
            for part in ("write_if", "read_if"):
                sub = getattr(obj, part, None)
                if sub is not None:
                    sub.log.setLevel(logging.WARNING)
        self.queue = []          # frames to stream, in order
        self.queued = Event()
        self.sent = []           # (index into queue, cycle when the file was handed over)
        self.irq_log = []        # (cycle, position) of every frame result
        self.out_times = []      # (wall seconds, simulated clocks) at each output frame's end

    def push(self, frame):
        self.queue.append(frame)
        self.queued.set()

    async def ps(self, active):
        """Run (or stop) the PS side's clock, between two aclk edges."""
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
            await First(RisingEdge(self.dut.irq), Timer(limit_cycles * 6.734, unit="ns"))
        await self.ps(True)
        assert int(self.dut.irq.value), f"no interrupt within {limit_cycles} clocks"


async def read_coefs(bus, params, parts):
    out = {}
    for part in parts:
        arr = np.empty((params.win_h, params.half_w), dtype=object)
        for v in range(params.win_h):
            for u in range(params.half_w):
                a = layout.coef_address(u, v, part, 0, params)
                val = (await bus.read32(a)) | ((await bus.read32(a + 4)) << 32)
                arr[v, u] = val - (1 << 64) if val >> 63 else val
        out[part] = arr
    return out


def box_for(tb, k, init_pos):
    """Position the front end latched at frame k's start of frame: the last
    result whose interrupt came before the frame was handed over."""
    t_sof = tb.sent[k]
    pos = init_pos
    for t, p in tb.irq_log:
        if t < t_sof:
            pos = p
    return pos


async def ps_initialise(tb, params, frame0, x0, y0, box_w, box_h, init_cfg):
    """Frame 0 through with tracking off (the front end learns the size and
    the output must equal the input), then the PS's initialisation: initial
    position, patch capture on frame 0 again, patch read, A and B computed
    and written, Hc derived. Returns the patch the PS read."""
    tb.push(frame0)
    out0 = await tb.wait_out(0)
    np.testing.assert_array_equal(out0, frame0, err_msg="tracking off: output != input")
    c = tb.ctrl
    await c.write(regs.INIT_POS, x0 | (y0 << 16))
    await c.write(regs.BOX_SIZE, box_w | (box_h << 16) | (1 << 28))
    await c.write(regs.IRQ_ENABLE, 0b111)
    await c.write(regs.COMMAND, regs.COMMAND_START_AT_INIT | regs.COMMAND_CAPTURE_PATCH)
    tb.push(frame0)
    await tb.wait_irq(3 * 2_475_000)
    st = await c.read(regs.IRQ_STATUS)
    assert st & regs.IRQ_STATUS_PATCH_DONE, f"IRQ_STATUS {st:#x}"
    await c.write(regs.IRQ_STATUS, regs.IRQ_STATUS_PATCH_DONE)
    words = [await tb.patch_bus.read32(4 * i)
             for i in range((params.patch_w * params.patch_h + 3) // 4)]
    patch = np.array(words, dtype="<u4").view(np.uint8)[:params.patch_w * params.patch_h]
    patch = patch.reshape(params.patch_h, params.patch_w)
    a, b = init_filter(patch, params, init_cfg)
    ar, ai, bq, _ = quantise_ab(a, b, params)
    for addr, word in layout.coef_words(ar, ai, bq, params):
        await tb.coef_bus.write32(addr, word)
    await c.write(regs.COMMAND, regs.COMMAND_H_FROM_PS)
    await tb.wait_irq(2_000_000)
    assert (await c.read(regs.IRQ_STATUS)) & regs.IRQ_STATUS_H_DONE
    await c.write(regs.IRQ_STATUS, regs.IRQ_STATUS_H_DONE)
    return patch


async def read_result(tb):
    """After a frame_done interrupt: the frame's results, then clear it."""
    c = tb.ctrl
    t_irq = tb.cycles()
    pos = await c.read(regs.POSITION)
    px, py = pos & 0x1FFF, (pos >> 16) & 0xFFF
    peak = await c.read(regs.PEAK)
    peak -= (peak >> 31) << 32
    res = dict(pos=(px, py), peak=peak, psr=await c.read(regs.PSR),
               cycles=await c.read(regs.CYCLES), flags=await c.read(regs.FLAGS),
               updated=bool((await c.read(regs.STATUS)) & regs.STATUS_UPDATED))
    await c.write(regs.IRQ_STATUS, regs.IRQ_STATUS_FRAME_DONE)
    tb.irq_log.append((t_irq, (px, py)))
    return res


@cocotb.test()
async def system_4k(dut):
    params = FixedParams()
    t_start = time.perf_counter()
    scene = get_scene(P["sequence"], width=P["width"], height=P["height"])
    nframes = min(P["frames"], len(scene))
    frames = [scene.frame(k) for k in range(nframes)]
    tb = SystemTB(dut)
    cocotb.start_soon(tb.feeder())
    await tb.reset()

    # -- the bit-exact model, initialised the way the PS will do it ---------
    init_cfg = InitConfig(seed=P["seed"])
    model = FixedTracker(params, psr_threshold=P.get("psr_threshold", 0.0), init_config=init_cfg)
    model.init(frames[0], scene.box(0))
    x0, y0 = model.pos
    box_w, box_h = int(round(scene.box(0)[2])), int(round(scene.box(0)[3]))

    patch = await ps_initialise(tb, params, frames[0], x0, y0, box_w, box_h, init_cfg)
    np.testing.assert_array_equal(patch, model.patch(frames[0], x0, y0), err_msg="patch")
    if P.get("check_coefs"):
        got = await read_coefs(tb.coef_bus, params, (layout.PART_H_RE, layout.PART_H_IM))
        assert [int(v) for v in got[layout.PART_H_RE].flat] == [int(v) for v in model.h_re.flat]
        assert [int(v) for v in got[layout.PART_H_IM].flat] == [int(v) for v in model.h_im.flat]
    await tb.wait_out(1)  # the capture frame leaves unchanged too
    c = tb.ctrl
    await c.write(regs.PSR_THRESHOLD, model.psr_threshold_q)
    await c.write(regs.CONTROL, regs.CONTROL_OPERATE | regs.CONTROL_TRACK | regs.CONTROL_UPDATE
                  | regs.CONTROL_BOX_EN)

    # -- tracking: frames 1..N ------------------------------------------------
    results, mismatches = [], 0
    colour = (255, 255, 0)
    for k in range(1, nframes):
        tb.push(frames[k])
    for k in range(1, nframes):
        await tb.wait_irq(3 * 2_475_000)
        rr = await read_result(tb)
        (px, py), peak, psr, cyc, flags = rr["pos"], rr["peak"], rr["psr"], rr["cycles"], rr["flags"]
        r = model.step(frames[k])
        ok = (px, py) == (r.cx, r.cy) and peak == r.peak and psr == r.psr
        mismatches += not ok
        results.append(dict(frame=k, rtl=[px, py], model=[r.cx, r.cy], peak=peak,
                            model_peak=r.peak, psr=psr, model_psr=r.psr, cycles=cyc,
                            flags=flags, match=ok))
        dut._log.info("frame %d: RTL (%d, %d) psr %.2f, model (%d, %d) psr %.2f, %d cycles%s",
                      k, px, py, psr / 65536, r.cx, r.cy, r.psr / 65536, cyc,
                      "" if ok else "  MISMATCH")
    # -- A, B and Hc after the last update, read back through the BRAM port
    coef_mismatch = None
    if P.get("check_coefs"):
        parts = (layout.PART_A_RE, layout.PART_A_IM, layout.PART_B, layout.PART_H_RE,
                 layout.PART_H_IM)
        got = await read_coefs(tb.coef_bus, params, parts)
        want = dict(zip(parts, (model.a_re, model.a_im, model.b, model.h_re, model.h_im)))
        coef_mismatch = sum(int(x) != int(y) for p_ in parts
                            for x, y in zip(got[p_].flat, want[p_].flat))
    # -- the output video: box at the position latched at each frame's start
    box_errors = 0
    for k in range(1, nframes):
        out = await tb.wait_out(k + 1)
        bx, by = box_for(tb, k + 1, (x0, y0))
        want = draw_box(frames[k], bx, by, box_w, box_h, 2, colour)
        if not np.array_equal(out, want):
            box_errors += 1
            dut._log.error("frame %d: output video differs from the input with the box at "
                           "(%d, %d) in %d pixels", k, bx, by, int(np.any(out != want, axis=2).sum()))
    stalls = int(dut.stalls.value)
    sink_errors = int(dut.sink_errors.value)
    result = dict(sequence=P["sequence"], width=P["width"], height=P["height"],
                  frames=nframes, init=[x0, y0], steps=results, mismatches=mismatches,
                  box_errors=box_errors, stalls=stalls, sink_errors=sink_errors,
                  coef_mismatches=coef_mismatch,
                  # frame 0 streams with Python asleep: the simulator's own speed
                  stream_cycles_per_s=(tb.out_times[0][1] - tb.t_reset[1])
                  / (tb.out_times[0][0] - tb.t_reset[0]),
                  sim_cycles=tb.cycles(), wall_s=time.perf_counter() - t_start)
    pathlib.Path(P["result"]).write_text(json.dumps(result, indent=1))
    assert mismatches == 0, f"{mismatches} frames differ from the model"
    assert not coef_mismatch, f"{coef_mismatch} A/B/Hc words differ from the model"
    assert box_errors == 0, f"{box_errors} output frames wrong"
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
    c = tb.ctrl
    thr = min(int(round(init.get("psr_threshold", 0.0) * 65536)), 2**32 - 1)
    await c.write(regs.PSR_THRESHOLD, thr)
    await c.write(regs.CONTROL, regs.CONTROL_OPERATE | regs.CONTROL_TRACK | regs.CONTROL_UPDATE
                  | regs.CONTROL_BOX_EN)
    _write_json(d / "ready.json", dict(init=[x0, y0]))
    k = 1
    while _wait_file(d / f"frame_{k}.npy", stop=d / "done"):
        tb.push(np.load(d / f"frame_{k}.npy"))
        await tb.wait_irq(3 * 2_475_000)
        r = await read_result(tb)
        r["pos"] = list(r["pos"])
        r["stalls"] = int(dut.stalls.value)
        _write_json(d / f"result_{k}.json", r)
        for old in (f"in_{k - 1}.bin", f"out_{k - 1}.bin", f"frame_{k - 1}.npy"):
            (pathlib.Path.cwd() / old).unlink(missing_ok=True)
            (d / old).unlink(missing_ok=True)
        k += 1
