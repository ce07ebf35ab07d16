# SPDX-License-Identifier: BSD-2-Clause
"""The RTL backend of ``make sim``: the cocotb system test of the emitted
Verilog (``sim/cosim/system_tb.py``) on Verilator or Icarus, with the
bit-exact model alongside.

``run_system(...)`` builds (once per configuration) and runs it, and returns
the JSON result the test wrote; ``run_rtl`` adapts that to ``sim/run.py``'s
report.
"""

import json
import pathlib
from dataclasses import dataclass

from rtl.flow.simulators import BUILD, build_dir_for, run_cocotb
from rtl.spec import timing
from rtl.spec.params import BUILD_MAX_HEIGHT, BUILD_MAX_WIDTH
from sw_ps.ops import FrameResult
from rtl.scale_model import reported_size
from sim.cosim.checks import tracker_settings

__all__ = ["run_system", "run_rtl", "RtlTracker", "RtlStep", "HDL", "check_frame_size"]

ROOT = pathlib.Path(__file__).resolve().parents[2]
HDL = pathlib.Path(__file__).resolve().parent / "hdl" / "tb_mosse.v"


def check_frame_size(width, height):
    """Raise ValueError (one line) unless the emitted design takes ``width`` x ``height``.

    The bench builds ``MosseTracker`` with its default frame limits; a larger
    frame would only show as framing errors and time-outs.
    """
    timing.raster(width, height)        # positive, whole beats
    if width > BUILD_MAX_WIDTH or height > BUILD_MAX_HEIGHT:
        raise ValueError(f"frame {width}x{height} is larger than the {BUILD_MAX_WIDTH}x"
                         f"{BUILD_MAX_HEIGHT} the RTL is elaborated for (rtl/spec/params.py)")


def run_system(*, sequence, frames, simulator="verilator", width=3840, height=2160, seed=0,
               check_coefs=False, psr_threshold=0.0, name=None, video_dir=None, scale=0.25,
               coast_threshold=0.0, scale_step=0, scale_margin=0.0):
    """Run the system test; returns its result dict (see system_tb.py).

    With ``video_dir``, the output video of the tracked frames is kept there
    as downscaled PNGs (``out_NNN.png``) before the raw files are removed.
    """
    from rtl.flow.build import emit_top
    check_frame_size(width, height)
    hdl = timing.bench_parameters(width, height)
    # the frame size is a Verilog parameter of the bench: one build per size
    build_name = f"{name or 'system'}_{width}x{height}"
    work = build_dir_for(build_name, simulator)
    work.mkdir(parents=True, exist_ok=True)
    top = emit_top(BUILD / build_name / "mosse_tracker.v")
    result = work / f"result_{sequence}_{frames}.json"
    if result.exists():
        result.unlink()
    params = dict(sequence=sequence, frames=frames, width=width, height=height,
                  workdir=str(work), seed=seed, check_coefs=check_coefs,
                  psr_threshold=psr_threshold, coast_threshold=coast_threshold,
                  scale_step=scale_step, scale_margin=scale_margin, result=str(result))
    try:
        run_cocotb(sources=[top, HDL], toplevel="tb_mosse", module="sim.cosim.system_tb",
                   simulator=simulator, build_name=build_name, params=params, timing=True,
                   hdl_parameters=hdl, test_filter="system_track")
    finally:
        if video_dir is not None:
            _save_video(work, video_dir, width, height, scale)
        for f in work.glob("*_[0-9]*.bin"):
            f.unlink()   # raw frames: large, rebuilt every run
    if not result.exists():
        raise RuntimeError(f"the system test wrote no result ({result})")
    return json.loads(result.read_text())


def _save_video(work, video_dir, width, height, scale):
    import cv2
    from ..video_io import tb_bytes_to_frame
    video_dir = pathlib.Path(video_dir)
    video_dir.mkdir(parents=True, exist_ok=True)
    outs = sorted(work.glob("out_*.bin"), key=lambda f: int(f.stem.split("_")[1]))
    for f in outs[2:]:   # 0: pass-through, 1: patch capture; then the tracked frames
        k = int(f.stem.split("_")[1]) - 1
        frame = tb_bytes_to_frame(f.read_bytes(), width, height)
        small = cv2.resize(frame, None, fx=scale, fy=scale, interpolation=cv2.INTER_AREA)
        cv2.imwrite(str(video_dir / f"out_{k:03d}.png"), cv2.cvtColor(small, cv2.COLOR_RGB2BGR))


def rtl_boxes(res, scene, tracker):
    """The boxes of a system run's result (``steps`` with ``size``, SIZE
    as read): the initial box's size, or SIZE with the scale search on."""
    from sw_ps.frames import box_at
    size = (scene.box(0)[2], scene.box(0)[3])
    positions = [res["init"]] + [s["rtl"] for s in res["steps"]]
    sizes = [size] + [reported_size(s["size"], tracker.get("scale_step", 0), size) for s in res["steps"]]
    return positions, [list(box_at(x, y, sz)) for (x, y), sz in zip(positions, sizes)]


def run_rtl(scene, frames, simulator="verilator", out=None, progress=True, tracker=None):
    """``sim/run.py`` backend: positions, boxes, steps and the RTL's figures.
    ``tracker`` holds :func:`run_system`'s tracker settings (psr_threshold,
    coast_threshold, scale_step, scale_margin)."""
    tracker = tracker or {}
    video = pathlib.Path(out) / "video" if out is not None else None
    res = run_system(sequence=scene.config.name, frames=frames, simulator=simulator,
                     width=scene.config.width, height=scene.config.height,
                     name=f"sim_{simulator}", video_dir=video, **tracker)
    positions, boxes = rtl_boxes(res, scene, tracker)
    steps = [dict(peak=None, psr=None, updated=None)] + [
        dict(peak=s["peak"], psr=s["psr"], updated=None) for s in res["steps"]]
    cycles = [s["cycles"] for s in res["steps"]]
    return dict(positions=positions, boxes=boxes, steps=steps, seconds=res["wall_s"],
                last_frame=scene.frame(frames - 1), mismatches=res["mismatches"],
                cycles_per_frame=cycles, flags=None, box_errors=res["box_errors"],
                stalls=res["stalls"], sim_cycles=res["sim_cycles"])


@dataclass
class RtlStep(FrameResult):
    """:attr:`RtlTracker.last`: the PS driver's :class:`~sw_ps.ops.FrameResult`
    of the frame and the bench's count of input stalls so far."""
    stalls: int = 0


class RtlTracker:
    """The emitted RTL as a tracker with ``FixedTracker``'s interface.

    ``init`` starts the co-simulation (``system_server`` in
    ``sim/cosim/system_tb.py``) in a child process for the frame size;
    ``update`` hands it one frame and waits for the RTL's result, read over
    AXI4-Lite by the PS driver's sequences (``sw_ps.driver``), which also
    initialise the filter. One build serves every run of the same frame size.
    Use it as a context manager, or call :meth:`close`, to end the
    co-simulation.

    Parameters
    ----------
    psr_threshold : float
        The PSR_THRESHOLD register.
    simulator : str
    timeout_s : float
        Longest wait for one frame's result.
    """

    name = "mosse4k-rtl"

    def __init__(self, params=None, *, psr_threshold=0.0, coast_threshold=0.0, scale_step=0,
                 scale_margin=0.0, simulator="verilator", timeout_s=900.0):
        from rtl.spec.params import FixedParams
        if params is not None and params != FixedParams():
            raise ValueError("RtlTracker runs the default FixedParams (the emitted design)")
        (self.psr_threshold, self.coast_threshold, self.scale_step,
         self.scale_margin) = tracker_settings(psr_threshold, coast_threshold, scale_step,
                                               scale_margin)
        self.simulator = simulator
        self.timeout_s = timeout_s
        self.proc = None
        self.last = None

    def init(self, frame, box):
        import os
        import subprocess
        import sys
        import tempfile
        import numpy as np
        from sw_ps.frames import check_box, check_frame
        check_frame(frame)
        check_box(box, frame.shape)
        h, w = frame.shape[:2]
        check_frame_size(w, h)
        self.size = (float(box[2]), float(box[3]))
        self.dir = pathlib.Path(tempfile.mkdtemp(prefix="rtl_serve_", dir=BUILD))
        np.save(self.dir / "frame_0.npy", frame)
        (self.dir / "init.json").write_text(json.dumps(dict(box=[float(v) for v in box],
                                                            psr_threshold=self.psr_threshold,
                                                            coast_threshold=self.coast_threshold,
                                                            scale_step=self.scale_step,
                                                            scale_margin=self.scale_margin)))
        self.k = 0
        self.log = open(self.dir / "sim.log", "w")
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "sim.cosim.rtl_run", "--serve", str(self.dir), "--width", str(w),
             "--height", str(h), "--simulator", self.simulator],
            cwd=str(ROOT), stdout=self.log, stderr=subprocess.STDOUT, env=dict(os.environ))
        init = self._wait(self.dir / "ready.json")
        self.pos = tuple(init["init"])
        return self

    def _wait(self, path):
        import time
        t0 = time.monotonic()
        while not path.exists():
            if self.proc.poll() is not None:
                raise RuntimeError(f"the RTL co-simulation ended (exit {self.proc.returncode}); "
                                   f"see {self.dir / 'sim.log'}")
            if time.monotonic() - t0 > self.timeout_s:
                raise TimeoutError(f"no {path.name} from the RTL after {self.timeout_s} s")
            time.sleep(0.02)
        return json.loads(path.read_text())

    def update(self, frame):
        import numpy as np
        from sw_ps.frames import box_at, check_frame
        check_frame(frame)
        self.k += 1
        tmp = self.dir / f"frame_{self.k}.tmp.npy"
        np.save(tmp, frame)
        tmp.rename(self.dir / f"frame_{self.k}.npy")
        r = self._wait(self.dir / f"result_{self.k}.json")
        self.last = RtlStep(**r)
        self.pos = (self.last.cx, self.last.cy)
        return True, box_at(*self.pos, reported_size(self.last.size, self.scale_step, self.size))

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False

    def close(self):
        """End the co-simulation and remove its run folder (raw frames)."""
        import shutil
        if self.proc is not None:
            if self.proc.poll() is None:
                (self.dir / "done").write_text("")
                try:
                    self.proc.wait(timeout=120)
                except Exception:
                    self.proc.kill()
            ok = self.proc.returncode == 0
            self.log.close()
            if ok:
                shutil.rmtree(self.dir, ignore_errors=True)  # keep it for the log on failure
        self.proc = None


def _serve(argv=None):
    import argparse
    ap = argparse.ArgumentParser(description="serve RTL tracking over a directory")
    ap.add_argument("--serve", required=True)
    ap.add_argument("--width", type=int, required=True)
    ap.add_argument("--height", type=int, required=True)
    ap.add_argument("--simulator", default="verilator")
    a = ap.parse_args(argv)
    from rtl.flow.build import emit_top
    name = f"serve_{a.width}x{a.height}"
    top = emit_top(BUILD / name / "mosse_tracker.v")
    run_cocotb(sources=[top, HDL], toplevel="tb_mosse", module="sim.cosim.system_tb",
               simulator=a.simulator, build_name=name, timing=True, test_filter="system_server",
               params=dict(serve_dir=a.serve, workdir=a.serve, width=a.width, height=a.height),
               hdl_parameters=timing.bench_parameters(a.width, a.height),
               test_dir=a.serve)


if __name__ == "__main__":
    _serve()
