"""The RTL backend of ``make sim``: the cocotb system test of the emitted
Verilog (``cocotb_tests/system_tb.py``) on Verilator or Icarus, with the
bit-exact model alongside.

``run_system(...)`` builds (once per configuration) and runs it, and returns
the JSON result the test wrote; ``run_rtl`` adapts that to ``sim/run.py``'s
report.
"""

import json
import pathlib

from cocotb_tests.harness import BUILD, build_dir_for, emit_verilog, run_cocotb

__all__ = ["run_system", "run_rtl", "TIMING", "HDL"]

ROOT = pathlib.Path(__file__).resolve().parent.parent
HDL = ROOT / "cocotb_tests" / "hdl" / "tb_mosse.v"
#: CTA-861 total sizes: 3840x2160 @ 60 (594 MHz pixel clock = 148.5 MHz at 4 ppc):
#: 4400 x 2250, 1100 clocks a line; 1920x1080 @ 60: 2200 x 1125.
TIMING = {(3840, 2160): (4400, 2250), (1920, 1080): (2200, 1125)}


def _timing(width, height):
    if (width, height) in TIMING:
        return TIMING[(width, height)]
    # other sizes (smaller tests): 10 % horizontal and 4 % vertical blanking
    return width + max(16, (width // 10) // 4 * 4), height + max(4, height // 25)


def run_system(*, sequence, frames, simulator="verilator", width=3840, height=2160, seed=0,
               check_coefs=False, psr_threshold=0.0, name=None, video_dir=None, scale=0.25):
    """Run the system test; returns its result dict (see system_tb.py).

    With ``video_dir``, the output video of the tracked frames is kept there
    as downscaled PNGs (``out_NNN.png``) before the raw files are removed.
    """
    from rtl.build import emit_top
    h_total, v_total = _timing(width, height)
    build_name = name or "system"
    work = build_dir_for(build_name, simulator)
    work.mkdir(parents=True, exist_ok=True)
    top = emit_top(BUILD / build_name / "mosse_tracker.v")
    result = work / f"result_{sequence}_{frames}.json"
    if result.exists():
        result.unlink()
    params = dict(sequence=sequence, frames=frames, width=width, height=height,
                  h_total=h_total, v_total=v_total, workdir=str(work), seed=seed,
                  check_coefs=check_coefs, psr_threshold=psr_threshold, result=str(result))
    hdl = dict(WIDTH=width, HEIGHT=height, H_TOTAL=h_total, V_TOTAL=v_total)
    try:
        run_cocotb(sources=[top, HDL], toplevel="tb_mosse", module="cocotb_tests.system_tb",
                   simulator=simulator, build_name=build_name, params=params, timing=True,
                   hdl_parameters=hdl)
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
    from .video_io import tb_bytes_to_frame
    video_dir = pathlib.Path(video_dir)
    video_dir.mkdir(parents=True, exist_ok=True)
    outs = sorted(work.glob("out_*.bin"), key=lambda f: int(f.stem.split("_")[1]))
    for f in outs[2:]:   # 0: pass-through, 1: patch capture; then the tracked frames
        k = int(f.stem.split("_")[1]) - 1
        frame = tb_bytes_to_frame(f.read_bytes(), width, height)
        small = cv2.resize(frame, None, fx=scale, fy=scale, interpolation=cv2.INTER_AREA)
        cv2.imwrite(str(video_dir / f"out_{k:03d}.png"), cv2.cvtColor(small, cv2.COLOR_RGB2BGR))


def run_rtl(scene, frames, simulator="verilator", out=None, progress=True):
    """``sim/run.py`` backend: positions, boxes, steps and the RTL's figures."""
    from .frames import box_at
    video = pathlib.Path(out) / "video" if out is not None else None
    res = run_system(sequence=scene.config.name, frames=frames, simulator=simulator,
                     width=scene.config.width, height=scene.config.height,
                     name=f"sim_{simulator}", video_dir=video)
    size = (scene.box(0)[2], scene.box(0)[3])
    positions = [res["init"]] + [s["rtl"] for s in res["steps"]]
    boxes = [list(box_at(x, y, size)) for x, y in positions]
    steps = [dict(peak=None, psr=None, updated=None)] + [
        dict(peak=s["peak"], psr=s["psr"], updated=None) for s in res["steps"]]
    cycles = [s["cycles"] for s in res["steps"]]
    return dict(positions=positions, boxes=boxes, steps=steps, seconds=res["wall_s"],
                last_frame=scene.frame(frames - 1), mismatches=res["mismatches"],
                cycles_per_frame=cycles, flags=None, box_errors=res["box_errors"],
                stalls=res["stalls"], sim_cycles=res["sim_cycles"])
