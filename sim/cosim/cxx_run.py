# SPDX-License-Identifier: BSD-2-Clause
"""The whole design on the C++ Verilator harness (:mod:`sim.cosim.cxx_sim`),
driven by the PS driver itself.

* :class:`CxxRunner` carries out :mod:`sw_ps.driver` sequences on the
  harness, synchronously, with the contract of
  :class:`sw_ps.model_io.ModelRunner` and ``CocotbRunner``;
* :class:`CxxBench` is what ``system_tb.SystemTB`` is to the cocotb bench:
  the frames queued, their start-of-frame cycles, the results' interrupt
  cycles, the output frames;
* :func:`run_system_cxx` is ``system_tb.system_track`` on it (the same
  sequence and checks; the result has ``run_system``'s keys) and
  :func:`run_rtl_cxx` its ``make sim`` backend;
* :class:`CxxTracker` is the RTL as a tracker (``FixedTracker``'s
  interface), in process: ``make eval``'s ``mosse4k-rtl``.
"""

import pathlib
import time

import numpy as np

from rtl.spec import layout
from rtl.spec.params import FixedParams
from rtl.scale_model import reported_size
from sim.cosim.checks import (BOX_THICKNESS, log_drawn, h_mismatches,
                              latency_summary, position_latency, step_record, tracker_settings,
                              video_error)
from sim.cosim.cxx_sim import TIMEOUT, CxxSim
from sim.cosim.rtl_run import RtlStep, check_frame_size
from sw_ps import driver, regs
from sw_ps.ops import BramRead, BramWrite, DriverError, RegRead, RegWrite, WaitIrq, run_sequence

__all__ = ["CxxRunner", "CxxBench", "CxxTracker", "run_system_cxx", "run_rtl_cxx",
           "failures"]

#: AXI4-Lite response names (RRESP/BRESP).
RESP = ("OKAY", "EXOKAY", "SLVERR", "DECERR")
#: Clocks an AXI4-Lite transaction may take before the runner gives up.
AXIL_TIMEOUT = 1000


class CxxRunner:
    """Carries out driver sequences on a :class:`~sim.cosim.cxx_sim.CxxSim`.

    Register ops are AXI4-Lite transactions on ``s_axi_ctrl_*`` (a response
    other than OKAY, or none, raises :class:`~sw_ps.ops.DriverError`: on
    the PS it would be a bus fault), BRAM ops single accesses of the native
    ports, and a :class:`~sw_ps.ops.WaitIrq` clocks until the interrupt,
    at most ``frames`` frame periods. The video flows throughout. The
    cycle of the last interrupt seen is :attr:`t_irq`.
    """

    def __init__(self, sim):
        self.sim = sim
        self.t_irq = None

    def _reg(self, op):
        off = regs.offset(op.name)
        if isinstance(op, RegRead):
            word, resp = self.sim.axil_read(off, AXIL_TIMEOUT)
        else:
            word, resp = None, self.sim.axil_write(off, op.word, 0xF, AXIL_TIMEOUT)
        if resp == TIMEOUT:
            raise DriverError(f"{op.name}: no AXI4-Lite response within {AXIL_TIMEOUT} clocks")
        if resp != 0:
            raise DriverError(f"{op.name}: AXI4-Lite response {RESP[resp]}")
        return None if word is None else regs.unpack(op.name, word)

    def do(self, op):
        """Carry out one op; returns what the sequence receives."""
        if isinstance(op, (RegRead, RegWrite)):
            return self._reg(op)
        if isinstance(op, BramRead):
            return self.sim.read32(op.port, op.addr)
        if isinstance(op, BramWrite):
            self.sim.write32(op.port, op.addr, op.word, op.strb)
            return None
        if isinstance(op, WaitIrq):
            limit = op.frames * self.sim.frame_clocks
            if self.sim.run_until_irq(limit) == TIMEOUT:
                raise DriverError(f"no interrupt within {limit} clocks ({op.cause} expected)")
            self.t_irq = self.sim.cycles
            return None
        raise TypeError(f"a driver sequence yielded {op!r}, not a driver op")

    def run(self, seq, before_wait=None):
        """Run sequence ``seq`` to its end; returns its value.

        ``before_wait(op)`` is called at every :class:`WaitIrq` before the
        wait: where the bench hands the PL the frame it is to act on.
        """
        return run_sequence(seq, self.do, before_wait)


class CxxBench:
    """The system bench on the C++ harness.

    Parameters
    ----------
    width, height : int
    keep_output : bool
        Record the output video (:meth:`wait_out` returns frames); without
        it the harness only checks the output's framing and stream rules.
    library : ctypes.CDLL or None
        A loaded harness (default: the current design's).
    """

    def __init__(self, width, height, *, keep_output=True, library=None):
        check_frame_size(width, height)
        self.sim = CxxSim(width, height, library=library)
        self.sim.sink_record(keep_output)
        self.runner = CxxRunner(self.sim)
        self.keep_output = keep_output
        self.queue = []          # frames handed to the source, in order
        self.irq_log = []        # (cycle, drawn part) of every result's two interrupts
        self.outputs = {}        # index -> output frame (RGB)
        self.t_reset = self.t_out0 = None   # (wall seconds, cycles) at reset, at output 0's end

    @property
    def sent(self):
        """Cycle at which the design took each frame's start of frame."""
        return self.sim.sof_cycles()

    def close(self):
        self.sim.close()

    def reset(self):
        self.sim.reset()
        self.t_reset = (time.perf_counter(), self.sim.cycles)

    def push(self, frame):
        self.queue.append(frame)
        self.sim.queue_frame(frame)

    def _collect(self):
        while self.keep_output:
            f = self.sim.take_frame()
            if f is None:
                return
            self.outputs[len(self.outputs)] = f

    def wait_out(self, n):
        """Clock until output frame ``n`` is complete; returns it (RGB, or None
        without ``keep_output``)."""
        done = self.sim.counters()["frames_out"]
        if done <= n:
            self.sim.run_until_frames_out(n + 1, (n + 2 - done) * self.sim.frame_clocks)
        self._collect()
        return self.outputs.get(n)

    def read_result(self):
        """The PS's read of a frame's result (after its interrupts); also
        returns the cycle of its position interrupt."""
        res = self.runner.run(driver.read_position())
        t_pos = self.runner.t_irq
        self.runner.run(driver.read_done(res))
        log_drawn(self.irq_log, res, t_pos, self.runner.t_irq)
        self._collect()
        return res, t_pos

    def initialise(self, params, frame0, x0, y0, box_w, box_h, init_cfg):
        """Frame 0 through with tracking off, then :func:`sw_ps.driver.initialise`
        with frame 0 again for the patch capture. Returns the patch the PS
        read and whether the pass-through frame differed from its input."""
        self.push(frame0)
        # timed before the frame is taken from the sink: the harness's own speed
        self.sim.run_until_frames_out(1, 2 * self.sim.frame_clocks)
        self.t_out0 = (time.perf_counter(), self.sim.cycles)
        out0 = self.wait_out(0)
        passthrough_bad = int(out0 is not None and not np.array_equal(out0, frame0))

        def feed(op):
            if op.cause == "patch_done":
                self.push(frame0)

        patch, _ = self.runner.run(driver.initialise(x0, y0, box_w, box_h, params, init_cfg,
                                                     BOX_THICKNESS), before_wait=feed)
        return patch, passthrough_bad


def _track(bench, model, frames, params, progress, paced=False):
    """Frames 1.. through the RTL and the model; returns the per-frame records.

    The frames follow each other at once, as a camera's do, or with
    ``paced`` each only after the previous frame's result: a frame the core
    is still busy for is skipped by the PL (an overrun) but not by the
    model, so a frame size whose frame period is shorter than the core's
    cycles (720p with the scale search) is run paced."""
    first = len(bench.queue)     # queue index of frame 1
    if not paced:
        for k in range(1, len(frames)):
            bench.push(frames[k])
    steps = []
    scale = 1.0 / params.psr_scale
    fh, fw = frames[0].shape[:2]
    for k in range(1, len(frames)):
        if paced:
            bench.push(frames[k])
        cap, cap_k = model.pos, model.decim
        res, t_pos = bench.read_result()
        r = model.step(frames[k])
        steps.append(step_record(k, res, r))
        sent, n = bench.sent, first + k - 1
        steps[-1]["latency_tb"] = position_latency(sent[n] if n < len(sent) else None, t_pos,
                                                   cap, cap_k, params, fw, fh)
        ok = steps[-1]["match"]
        if progress:
            print(f"frame {k}: RTL ({res.cx}, {res.cy}) psr {res.psr * scale:.2f}, model "
                  f"({r.cx}, {r.cy}) psr {r.psr * scale:.2f}, {res.cycles} cycles, latency "
                  f"{res.latency} (bench {steps[-1]['latency_tb']})"
                  + ("" if ok else "  MISMATCH"), flush=True)
    return steps


def _check_video(bench, frames, init_box):
    """Output frames 2.. equal their input with the box (position and SIZE)
    latched at the frame's start; returns how many differ."""
    errors = 0
    for k in range(1, len(frames)):
        msg = video_error(bench, frames, k, init_box, bench.wait_out(k + 1))
        if msg:
            errors += 1
            print(msg, flush=True)
    return errors


def _save_video(bench, video_dir, scale):
    """The tracked frames' output (0: pass-through, 1: capture) as downscaled PNGs."""
    import cv2
    video_dir = pathlib.Path(video_dir)
    video_dir.mkdir(parents=True, exist_ok=True)
    for n, frame in sorted(bench.outputs.items())[2:]:
        small = cv2.resize(frame, None, fx=scale, fy=scale, interpolation=cv2.INTER_AREA)
        cv2.imwrite(str(video_dir / f"out_{n - 1:03d}.png"), cv2.cvtColor(small, cv2.COLOR_RGB2BGR))


def failures(res):
    """One phrase per failed check of a :func:`run_system_cxx` result."""
    checks = [
        (res["mismatches"], "frames differ from the model"),
        (res["latency_errors"], "frames' LATENCY differs from the bench's measure"),
        (res["coef_mismatches"], "A/B/Hc words differ from the model"),
        (res["box_errors"], "output frames wrong"),
        (res["passthrough_errors"], "pass-through frames differ from their input"),
        (res["patch_mismatches"], "patch bytes differ from the model"),
        (res["h_init_mismatches"], "Hc words after h_from_ps differ from the model"),
        (res["stalls"], "clocks of input tready low with no back-pressure"),
        (res["sink_errors"], "framing errors on the output"),
        (res["stream_errors"], "AXI4-Stream rule violations on the output"),
    ]
    return [f"{n} {what}" for n, what in checks if n]


def _system_track(bench, scene, frames, params, *, seed, check_coefs, psr_threshold, progress,
                  coast_threshold=0.0, scale_step=0, scale_margin=0.0, paced=False):
    """The body of :func:`run_system_cxx` on an open bench."""
    from sim.model import FixedTracker
    from sw_ps.init import InitConfig
    bench.reset()
    # -- the bit-exact model, initialised the way the PS will do it
    init_cfg = InitConfig(seed=seed)
    model = FixedTracker(params, psr_threshold=psr_threshold, init_config=init_cfg,
                         coast_threshold=coast_threshold, scale_step=scale_step,
                         scale_margin=scale_margin)
    model.init(frames[0], scene.box(0))
    x0, y0 = model.pos
    box_w, box_h = int(round(scene.box(0)[2])), int(round(scene.box(0)[3]))

    patch, pass_bad = bench.initialise(params, frames[0], x0, y0, box_w, box_h, init_cfg)
    patch_bad = int(np.count_nonzero(patch != model.patch(frames[0], x0, y0)))
    h_bad = coef_bad = None
    if check_coefs:
        h_parts = (layout.PART_H_RE, layout.PART_H_IM)
        h_bad = h_mismatches(bench.runner.run(driver.read_coefficients(params, h_parts)),
                             model, h_parts)
    pass_bad += int(not np.array_equal(bench.wait_out(1), frames[0]))  # the capture frame
    bench.runner.run(driver.start_tracking(model.psr_threshold_q, **model.scale_registers()))

    steps = _track(bench, model, frames, params, progress, paced)
    # -- A, B and Hc after the last update, read back through the BRAM port
    if check_coefs:
        coef_bad = h_mismatches(bench.runner.run(driver.read_coefficients(params)), model,
                                driver.COEF_PARTS)
    box_errors = _check_video(bench, frames, (x0, y0, box_w, box_h))
    c = bench.sim.counters()
    (w0, c0), (w1, c1) = bench.t_reset, bench.t_out0
    return dict(frames=len(frames), init=[x0, y0], steps=steps,
                mismatches=sum(not st["match"] for st in steps), box_errors=box_errors,
                **latency_summary(steps),
                stalls=c["stalls"], sink_errors=c["sink_errors"],
                stream_errors=c["stream_errors"], coef_mismatches=coef_bad,
                h_init_mismatches=h_bad, passthrough_errors=pass_bad, patch_mismatches=patch_bad,
                # frame 0 streams in one call of the harness: the simulator's own speed
                stream_cycles_per_s=(c1 - c0) / (w1 - w0),
                cycles_per_s=c["cycles"] / (c["busy_ns"] * 1e-9),
                wall_cycles_per_s=(c["cycles"] - c0) / (time.perf_counter() - w0),
                sim_cycles=c["cycles"])


def run_system_cxx(*, sequence, frames, width=3840, height=2160, seed=0, check_coefs=False,
                   psr_threshold=0.0, video_dir=None, scale=0.25, check=True, progress=False,
                   library=None, coast_threshold=0.0, scale_step=0, scale_margin=0.0,
                   paced=False):
    """``system_tb.system_track`` on the C++ harness; returns its result dict.

    The sequence and the checks are the cocotb bench's: frame 0 passes
    through unchanged with tracking off, the PS driver initialises (the
    capture frame is frame 0 again, also unchanged), then frames 1.. are
    tracked, every frame's position, peak and PSR compared with
    :class:`sim.model.FixedTracker` and every output frame with its input
    plus the box at the position latched at its start of frame; with
    ``check_coefs``, Hc after ``h_from_ps`` and A, B, Hc after the last
    frame are read back and compared word for word.

    The keys are ``run_system``'s (sequence, width, height, frames, init,
    steps, mismatches, box_errors, stalls, sink_errors, coef_mismatches,
    stream_cycles_per_s, sim_cycles, wall_s) and ``cycles_per_s`` (clocks
    over the time spent clocking the model, over the whole run),
    ``wall_cycles_per_s`` (clocks over the wall time from reset to the end,
    Python included), ``stream_errors``, ``h_init_mismatches``,
    ``passthrough_errors`` and ``patch_mismatches``. With ``check`` an
    ``AssertionError`` lists every failed check (``video_dir`` is written
    first). ``frames`` counts frame 0; ``video_dir`` keeps the tracked
    frames' output, downscaled by ``scale``, as ``out_NNN.png``.
    """
    from sim.scenes import get_scene
    params = FixedParams()
    t_start = time.perf_counter()
    scene = get_scene(sequence, width=width, height=height)
    frames = [scene.frame(k) for k in range(min(frames, len(scene)))]
    bench = CxxBench(width, height, library=library)
    try:
        res = _system_track(bench, scene, frames, params, seed=seed, check_coefs=check_coefs,
                            psr_threshold=psr_threshold, progress=progress,
                            coast_threshold=coast_threshold, scale_step=scale_step,
                            scale_margin=scale_margin, paced=paced)
    finally:
        if video_dir is not None:
            _save_video(bench, video_dir, scale)
        bench.close()
    res = dict(sequence=sequence, width=width, height=height, **res,
               wall_s=time.perf_counter() - t_start)
    if check and failures(res):
        raise AssertionError(f"C++ harness, {sequence} {width}x{height}: "
                             + "; ".join(failures(res)))
    return res


def run_rtl_cxx(scene, frames, out=None, progress=True, tracker=None):
    """``sim/run.py``'s ``verilator`` backend: positions, boxes, steps and the
    RTL's figures (``tracker``: as :func:`sim.cosim.rtl_run.run_rtl`)."""
    from sim.cosim.rtl_run import rtl_boxes
    tracker = tracker or {}
    video = pathlib.Path(out) / "video" if out is not None else None
    res = run_system_cxx(sequence=scene.config.name, frames=frames, width=scene.config.width,
                         height=scene.config.height, video_dir=video, progress=progress,
                         **tracker)
    positions, boxes = rtl_boxes(res, scene, tracker)
    steps = [dict(peak=None, psr=None, updated=None)] + [
        dict(peak=s["peak"], psr=s["psr"], updated=None) for s in res["steps"]]
    return dict(positions=positions, boxes=boxes, steps=steps, seconds=res["wall_s"],
                last_frame=scene.frame(frames - 1), mismatches=res["mismatches"],
                cycles_per_frame=[s["cycles"] for s in res["steps"]], flags=None,
                box_errors=res["box_errors"], stalls=res["stalls"], sim_cycles=res["sim_cycles"],
                cycles_per_s=res["cycles_per_s"])


class CxxTracker:
    """The emitted RTL on the C++ harness as a tracker with ``FixedTracker``'s interface.

    ``init`` resets the design, streams the first frame through and
    initialises the filter with the PS driver's sequences (the capture
    frame is the first frame again); ``update`` streams one frame and
    returns the position the driver reads after its interrupt. Everything
    runs in this process; the output video is checked (framing, stream
    rules) but not kept. :attr:`last` is an :class:`~sim.cosim.rtl_run.RtlStep`
    (the driver's ``FrameResult`` and the input stall count). Use it as a
    context manager, or call :meth:`close`.

    Parameters
    ----------
    psr_threshold : float
        The PSR_THRESHOLD register.
    library : ctypes.CDLL or None
        A loaded harness (default: the current design's).
    """

    name = "mosse4k-rtl"

    def __init__(self, params=None, *, psr_threshold=0.0, coast_threshold=0.0, scale_step=0,
                 scale_margin=0.0, library=None):
        if params is not None and params != FixedParams():
            raise ValueError("CxxTracker runs the default FixedParams (the emitted design)")
        (self.psr_threshold, self.coast_threshold, self.scale_step,
         self.scale_margin) = tracker_settings(psr_threshold, coast_threshold, scale_step,
                                               scale_margin)
        self.library = library
        self.bench = None
        self.last = None

    def init(self, frame, box, seed=0):
        from rtl.stream.window_model import clamp_position
        from sw_ps.frames import box_centre, check_box, check_frame
        from sw_ps.init import InitConfig
        check_frame(frame)
        check_box(box, frame.shape)
        h, w = frame.shape[:2]
        check_frame_size(w, h)
        self.close()
        params = FixedParams()
        self.size = (float(box[2]), float(box[3]))
        self.bench = CxxBench(w, h, keep_output=False, library=self.library)
        self.bench.reset()
        x0, y0 = clamp_position(*box_centre(box), w, h)
        bw, bh = int(round(box[2])), int(round(box[3]))
        self.bench.initialise(params, frame, x0, y0, bw, bh, InitConfig(seed=seed))
        self.bench.wait_out(1)
        self.bench.runner.run(driver.start_tracking(
            driver.psr_threshold_q(self.psr_threshold, params),
            coast_threshold=driver.psr_threshold_q(self.coast_threshold, params),
            scale_step=self.scale_step, scale_margin=driver.scale_margin_q(self.scale_margin)))
        self.pos = (x0, y0)
        return self

    def update(self, frame):
        from sw_ps.frames import box_at, check_frame
        check_frame(frame)
        if self.bench is None:
            raise RuntimeError("CxxTracker.update before init")
        self.bench.push(frame)
        res, _ = self.bench.read_result()
        self.last = RtlStep(**res.as_dict(), stalls=self.bench.sim.counters()["stalls"])
        self.pos = (self.last.cx, self.last.cy)
        return True, box_at(*self.pos, reported_size(self.last.size, self.scale_step, self.size))

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False

    def close(self):
        """Free the simulation (idempotent)."""
        if self.bench is not None:
            self.bench.close()
        self.bench = None


def _train(argv=None):
    """The training run of :func:`sim.cosim.cxx_sim.build_library`'s
    profile-guided build: a short 720p system run (reset, pass-through,
    initialisation through the PS driver, tracked frames with updates) on
    the instrumented library named, which writes its profile at exit."""
    import argparse
    from sim.cosim.cxx_sim import load_library
    ap = argparse.ArgumentParser(description=_train.__doc__.splitlines()[0])
    ap.add_argument("--train", required=True, metavar="LIBRARY")
    a = ap.parse_args(argv)
    run_system_cxx(sequence="reef_haze", frames=4, width=1280, height=720, check_coefs=True,
                   check=False, library=load_library(a.train))


if __name__ == "__main__":
    _train()
