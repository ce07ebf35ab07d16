# SPDX-License-Identifier: BSD-2-Clause
"""``make bench``: figures, printed and written to ``build/bench/bench.json``.

* simulated clocks per second and seconds per 4K frame
  (``rtl.spec.timing.FRAME_CLOCKS_4K`` clocks) of
  the emitted Verilog: the HDL video source on Verilator (the fast path), the
  cocotbext-axi-driven video path on Verilator (Python on every clock), and
  the HDL video source on Icarus (measured on a 720p frame; speed per clock
  does not depend on the frame size);
* the bit-exact model's frames per second of CPU time on 4K frames (tracker
  steps only), with the compiled kernel (``model_frames_per_s``) and with the
  numpy models (``model_frames_per_s_numpy``);
* the hardware's frame rate at ``rtl.spec.timing.CLOCK_HZ`` implied by the
  cycle counts, and the worst-case processing cycles per frame beside that
  frame budget;
* the FFT's SQNR table (``sim/fft_sqnr.py``).

Machines here are shared and noisy: the figures of one run are comparable
with each other (ratios), not with another run's.
"""

import argparse
import json
import pathlib
import time

from rtl.spec.timing import CLOCK_HZ, FRAME_CLOCKS_4K as FRAME_CLOCKS

__all__ = ["main"]


def model_speed(frames=20, kernel=True):
    """CPU frames per second of the bit-exact model's steps on 4K frames.

    CPU time (``time.process_time``) of ``FixedTracker.step`` alone; the
    frames are rendered outside the timed region. ``kernel`` chooses the
    compiled kernel (required) or the numpy models.
    """
    from sim.model import FixedTracker
    from sim.scenes import DEFAULT_SEQUENCE, get_scene
    scene = get_scene(DEFAULT_SEQUENCE, frames=frames + 1)
    t = FixedTracker(kernel=kernel).init(scene.frame(0), scene.box(0))
    spent = 0.0
    for k in range(1, frames + 1):
        f = scene.frame(k)
        t0 = time.process_time()
        t.step(f)
        spent += time.process_time() - t0
    return frames / spent


def cocotb_stream_speed(lines=24, width=3840):
    from rtl.flow.simulators import BUILD, build_dir_for, run_cocotb
    from rtl.flow.build import emit_top
    name = "bench_cocotbext"
    top = emit_top(BUILD / name / "mosse_tracker.v")
    res = build_dir_for(name, "verilator") / "speed.json"
    run_cocotb(sources=[top], toplevel="mosse_tracker", module="sim.cosim.bench_tb",
               simulator="verilator", build_name=name,
               params=dict(lines=lines, width=width, result=str(res)))
    return json.loads(res.read_text())["cycles_per_s"]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="build/bench")
    ap.add_argument("--skip-icarus", action="store_true")
    a = ap.parse_args(argv)
    out = pathlib.Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    from sim.fft_sqnr import table
    from sim.cosim.rtl_run import run_system

    print("bench: FFT SQNR ...", flush=True)
    sqnr = table()
    print("bench: bit-exact model on 4K frames (kernel, then numpy models) ...", flush=True)
    model_fps = model_speed(kernel=True)
    model_py_fps = model_speed(frames=8, kernel=False)
    print("bench: Verilator, HDL video source, 4K ...", flush=True)
    vf = run_system(sequence="reef_haze", frames=2, simulator="verilator",
                    name="system_verilator")
    worst = max(s["cycles"] for s in vf["steps"])
    print("bench: Verilator, cocotbext-axi video source ...", flush=True)
    vc = cocotb_stream_speed()
    speeds = {"verilator_fast": vf["stream_cycles_per_s"], "verilator_cocotb": vc}
    if not a.skip_icarus:
        print("bench: Icarus, HDL video source, 720p ...", flush=True)
        ic = run_system(sequence="reef_haze", frames=2, simulator="icarus", width=1280,
                        height=720, name="system_icarus")
        speeds["icarus"] = ic["stream_cycles_per_s"]
    res = {
        "sim_cycles_per_s": {k: round(v) for k, v in speeds.items()},
        "sim_s_per_4k_frame": {k: round(FRAME_CLOCKS / v, 1) for k, v in speeds.items()},
        "model_frames_per_s": round(model_fps, 2),
        "model_frames_per_s_numpy": round(model_py_fps, 2),
        "hw_fps_at_148_5mhz": round(CLOCK_HZ / FRAME_CLOCKS, 2),
        "hw_fps_processing_bound": round(CLOCK_HZ / worst, 1),
        "worst_case_cycles_per_frame": worst,
        "frame_budget_cycles": FRAME_CLOCKS,
        "fft_sqnr_db": sqnr,
    }
    (out / "bench.json").write_text(json.dumps(res, indent=2))
    print()
    print(f"{'path':18s} {'clocks/s':>12s} {'s per 4K frame':>15s}")
    for k, v in speeds.items():
        print(f"{k:18s} {v:12,.0f} {FRAME_CLOCKS / v:15.1f}")
    if "verilator_fast" in speeds and "verilator_cocotb" in speeds:
        print(f"fast path / cocotbext-axi path: {speeds['verilator_fast'] / speeds['verilator_cocotb']:.1f}x")
    print(f"bit-exact model: {model_fps:.1f} frames/s CPU on 4K frames with the compiled kernel, "
          f"{model_py_fps:.1f} with the numpy models ({model_fps / model_py_fps:.1f}x)")
    print(f"hardware at {CLOCK_HZ / 1e6:g} MHz: {res['hw_fps_at_148_5mhz']} frames/s (one 4K60 "
          f"frame is {FRAME_CLOCKS:,} clocks); processing alone would allow {res['hw_fps_processing_bound']} "
          f"frames/s")
    print(f"worst-case processing: {worst:,} clocks a frame, {100 * worst / FRAME_CLOCKS:.1f} % "
          f"of the {FRAME_CLOCKS:,}-clock budget")
    print(f"wrote {out / 'bench.json'}")
    return res


if __name__ == "__main__":
    main()
