# SPDX-License-Identifier: BSD-2-Clause
"""``make bench``: figures, printed and written to ``build/bench/bench.json``.

* simulated clocks per second and seconds per 4K frame
  (``rtl.spec.timing.FRAME_CLOCKS_4K`` clocks) of
  the emitted Verilog: the cocotb bench's HDL video source on Verilator (the
  fast path of the cocotb bench), the cocotbext-axi-driven video path on
  Verilator (Python on every clock), the C++ harness on Verilator
  (``verilator_cpp``, ``sim/cosim/cxx_run.py``: clocks over the time spent
  clocking the model in a whole 4K run, PS driver traffic included; the
  whole run's wall-time figure, Python included, is printed beside it) and
  the HDL video source on Icarus (measured on a 720p frame; speed per clock
  does not depend on the frame size);
* the bit-exact model's frames per second of CPU time on 4K frames (tracker
  steps only), with the compiled kernel (``model_frames_per_s``) and with the
  numpy models (``model_frames_per_s_numpy``);
* the hardware's frame rate at ``rtl.spec.timing.CLOCK_HZ`` implied by the
  cycle counts, and the worst-case processing cycles per frame beside that
  frame budget;
* the FFT's SQNR table (``sim/fft_sqnr.py``).

With ``--docs``, the speed table and its ratios also replace the block
between the ``make bench`` markers of ``docs/simulation.md``, so the figures
there are always one run's, as printed.

Machines here are shared and noisy: the figures of one run are comparable
with each other (ratios), not with another run's.
"""

import argparse
import json
import pathlib
import time

from rtl.flow.tools import replace_block, thousands as _n
from rtl.spec.timing import CLOCK_HZ, FRAME_CLOCKS_4K as FRAME_CLOCKS

__all__ = ["main", "docs_block", "frame_block"]

#: The markers of the generated block in ``docs/simulation.md``.
BEGIN, END = "<!-- make bench: begin -->", "<!-- make bench: end -->"
#: The markers of the frame block of ``docs/core.md`` (:func:`frame_block`).
FRAME_BEGIN, FRAME_END = "<!-- make bench: frame begin -->", "<!-- make bench: frame end -->"
#: What each path of ``sim_cycles_per_s`` runs (the table's rows, in order).
PATHS = {
    "verilator_cpp": ("Verilator, C++ harness", "`sim/cosim/cxx/harness.cpp` around the "
                      "Verilated design, a whole 4K run (2 frames) with the PS driver's "
                      "traffic; clocks over the time spent clocking the model"),
    "verilator_fast": ("Verilator, HDL source", "`tb_mosse.v`, Python asleep"),
    "verilator_cocotb": ("Verilator, cocotbext-axi source", "`AxiStreamSource`/`Sink` on the "
                         "video ports, Python on every clock"),
    "icarus": ("Icarus, HDL source, on 720p frames", "`tb_mosse.v`"),
}


def model_speed(frames=20, kernel=True, repeats=3):
    """CPU frames per second of the bit-exact model's steps on 4K frames.

    CPU time (``time.process_time``) of ``FixedTracker.step`` alone; the
    frames are rendered outside the timed region. ``kernel`` chooses the
    compiled kernel (required) or the numpy models. The sequence runs
    ``repeats`` times from its first frame and the fastest run counts: on a
    shared machine the other runs measure the neighbours.
    """
    from sim.model import FixedTracker
    from sim.scenes import DEFAULT_SEQUENCE, get_scene
    scene = get_scene(DEFAULT_SEQUENCE, frames=frames + 1)
    video = [scene.frame(k) for k in range(frames + 1)]
    best = 0.0
    for _ in range(repeats):
        t = FixedTracker(kernel=kernel).init(video[0], scene.box(0))
        t0 = time.process_time()
        for f in video[1:]:
            t.step(f)
        best = max(best, frames / (time.process_time() - t0))
    return best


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


def docs_block(res):
    """The Markdown of the generated block: the speed table and its ratios."""
    speeds = res["sim_cycles_per_s"]
    rows = [f"| path | what runs | clocks/s | seconds per 4K frame ({_n(FRAME_CLOCKS)} clocks) |",
            "|---|---|---|---|"]
    for key, (name, what) in PATHS.items():
        if key in speeds:
            rows.append(f"| {name} (`{key}`) | {what} | {_n(speeds[key])} | "
                        f"{res['sim_s_per_4k_frame'][key]} |")
    prose = (
        f"The C++ harness is {speeds['verilator_cpp'] / speeds['verilator_fast']:.1f} times the "
        f"cocotb bench's fast path on the same simulator, and its whole 4K run, Python (the PS "
        f"driver, the model, the video checks) included, ran at "
        f"{_n(res['verilator_cpp_wall_cycles_per_s'])} clocks/s. The fast path is "
        f"{speeds['verilator_fast'] / speeds['verilator_cocotb']:.1f} times the cocotbext-axi "
        f"path. The bit-exact model runs at {res['model_frames_per_s']} frames/s of CPU on 4K "
        f"frames with its compiled kernel, {res['model_frames_per_s_numpy']} with the numpy "
        f"models (it only looks at the windows). The hardware runs at the video's 60 frames/s "
        f"at {CLOCK_HZ / 1e6:g} MHz; its {_n(res['worst_case_cycles_per_frame'])} clocks of "
        f"processing a frame would allow {res['hw_fps_processing_bound']}. The position is "
        f"published {_n(res['position_latency_clocks'])} clocks "
        f"({res['position_latency_us']} us) after the tracking window's last pixel "
        f"(`position_latency_clocks`, the C++ harness's 4K run).")
    return "\n".join([BEGIN, "", *rows, "", prose, "", END])


def frame_block(res):
    """The Markdown of the frame block of ``docs/core.md``: the processing
    cycles and the position latency of the C++ harness's 4K run."""
    worst, budget = res["worst_case_cycles_per_frame"], res["frame_budget_cycles"]
    lat = res["position_latency_clocks"]
    rows = ["| figure (`make bench`, C++ harness, 3840x2160, the tracker as `make eval` runs it) "
            "| clocks | |", "|---|---|---|",
            f"| processing a frame, three scales and the update (`CYCLES`, the same every frame) "
            f"| {_n(worst)} | {100 * worst / budget:.1f} % of the {_n(budget)}-clock frame |",
            f"| position latency: the tracking window's last pixel to the `position` interrupt "
            f"(`LATENCY`, equal to the bench's own measure) | {_n(lat)} | "
            f"{res['position_latency_us']} us |"]
    return "\n".join([FRAME_BEGIN, "", *rows, "", FRAME_END])


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="build/bench")
    ap.add_argument("--skip-icarus", action="store_true")
    ap.add_argument("--docs", help="Markdown file whose make-bench block is rewritten")
    ap.add_argument("--core-docs", help="Markdown file whose make-bench frame block is rewritten")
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
    print("bench: Verilator, cocotbext-axi video source ...", flush=True)
    vc = cocotb_stream_speed()
    print("bench: Verilator, C++ harness, 4K ...", flush=True)
    from sim.cosim.cxx_run import run_system_cxx
    # the tracker as make eval runs it (three scales, the update): the
    # processing does not depend on the image, so this is the worst case
    from sim.eval.protocol import TRACKER_SETTINGS
    vx = run_system_cxx(sequence="reef_haze", frames=2, **TRACKER_SETTINGS)
    worst = max(s["cycles"] for s in vx["steps"])
    if vx["latency_errors"]:
        raise SystemExit(f"bench: LATENCY differs from the bench's own measure on "
                         f"{vx['latency_errors']} frames")
    speeds = {"verilator_fast": vf["stream_cycles_per_s"], "verilator_cocotb": vc,
              "verilator_cpp": vx["cycles_per_s"]}
    if not a.skip_icarus:
        print("bench: Icarus, HDL video source, 720p ...", flush=True)
        ic = run_system(sequence="reef_haze", frames=2, simulator="icarus", width=1280,
                        height=720, name="system_icarus")
        speeds["icarus"] = ic["stream_cycles_per_s"]
    res = {
        "sim_cycles_per_s": {k: round(v) for k, v in speeds.items()},
        # the C++ harness's whole run, Python (PS driver, model, checks) included
        "verilator_cpp_wall_cycles_per_s": round(vx["wall_cycles_per_s"]),
        "sim_s_per_4k_frame": {k: round(FRAME_CLOCKS / v, 1) for k, v in speeds.items()},
        "model_frames_per_s": round(model_fps, 2),
        "model_frames_per_s_numpy": round(model_py_fps, 2),
        "hw_fps_at_148_5mhz": round(CLOCK_HZ / FRAME_CLOCKS, 2),
        "hw_fps_processing_bound": round(CLOCK_HZ / worst, 1),
        "worst_case_cycles_per_frame": worst,
        "frame_budget_cycles": FRAME_CLOCKS,
        # the bench's own measure (equal to LATENCY): the tracking window's
        # last pixel on s_axis_video to the position interrupt
        "position_latency_clocks": vx["position_latency_clocks"],
        "position_latency_us": round(vx["position_latency_clocks"] / CLOCK_HZ * 1e6, 1),
        "fft_sqnr_db": sqnr,
    }
    (out / "bench.json").write_text(json.dumps(res, indent=2))
    print()
    print(f"{'path':18s} {'clocks/s':>12s} {'s per 4K frame':>15s}")
    for k, v in speeds.items():
        print(f"{k:18s} {v:12,.0f} {FRAME_CLOCKS / v:15.1f}")
    if "verilator_fast" in speeds and "verilator_cocotb" in speeds:
        print(f"fast path / cocotbext-axi path: {speeds['verilator_fast'] / speeds['verilator_cocotb']:.1f}x")
    print(f"C++ harness / fast path: {speeds['verilator_cpp'] / speeds['verilator_fast']:.1f}x; "
          f"the C++ harness's whole 4K run, Python included: "
          f"{vx['wall_cycles_per_s']:,.0f} clocks/s")
    print(f"bit-exact model: {model_fps:.1f} frames/s CPU on 4K frames with the compiled kernel, "
          f"{model_py_fps:.1f} with the numpy models ({model_fps / model_py_fps:.1f}x)")
    print(f"hardware at {CLOCK_HZ / 1e6:g} MHz: {res['hw_fps_at_148_5mhz']} frames/s (one 4K60 "
          f"frame is {FRAME_CLOCKS:,} clocks); processing alone would allow {res['hw_fps_processing_bound']} "
          f"frames/s")
    print(f"worst-case processing: {worst:,} clocks a frame, {100 * worst / FRAME_CLOCKS:.1f} % "
          f"of the {FRAME_CLOCKS:,}-clock budget")
    print(f"position latency: {res['position_latency_clocks']:,} clocks "
          f"({res['position_latency_us']} us) from the tracking window's last pixel to the "
          f"position interrupt (LATENCY, equal to the bench's own measure)")
    print(f"wrote {out / 'bench.json'}")
    if a.docs:
        if "icarus" not in speeds:
            raise SystemExit("--docs needs every path: drop --skip-icarus")
        replace_block(a.docs, docs_block(res), BEGIN, END)
        print(f"wrote the speed table into {a.docs}")
    if a.core_docs:
        replace_block(a.core_docs, frame_block(res), FRAME_BEGIN, FRAME_END)
        print(f"wrote the frame figures into {a.core_docs}")
    return res


if __name__ == "__main__":
    main()
