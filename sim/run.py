# SPDX-License-Identifier: BSD-2-Clause
"""``make sim``: run a synthetic 4K sequence through the tracker and report.

Backends
--------
``model``
    The bit-exact model (``sim/model.py``).
``verilator``
    The emitted Verilog, cycle by cycle, on Verilator in the C++ harness
    (``sim/cosim/cxx_run.py``), with the bit-exact model alongside
    (``rtl_model_mismatches`` counts frames whose position, peak or PSR
    differ).
``cocotb`` / ``icarus``
    The same through the cocotb system bench (``sim/cosim/rtl_run.py``,
    the reference harness) on Verilator or on Icarus.

Writes ``report.json``, ``last_frame.png`` (annotated, downscaled, with a
full-resolution inset around the target) and ``trajectory.png`` to ``--out``.
"""

import argparse
import json
import pathlib
import sys
import time

import cv2
import numpy as np

from rtl.spec.params import FixedParams
from sw_ps.frames import box_at
from .metrics import evaluate
# make eval's tracker settings on every backend: make sim runs the tracker as it is evaluated
from .eval.protocol import TRACKER_SETTINGS
from .model import FixedTracker

__all__ = ["run_model", "annotate", "plot_trajectory", "main"]

BACKENDS = ("model", "verilator", "cocotb", "icarus")
#: The cocotb bench's simulator of each backend that runs through it.
COCOTB_SIMULATORS = {"cocotb": "verilator", "icarus": "icarus"}


def annotate(frame, pred_box, gt_box, scale=0.25, inset=256):
    """Downscaled RGB frame with the predicted (red) and true (green) boxes,
    and a full-resolution inset around the prediction in the top-left."""
    small = cv2.resize(frame, None, fx=scale, fy=scale, interpolation=cv2.INTER_AREA)

    def rect(img, box, colour, s, t):
        x, y, w, h = box
        cv2.rectangle(img, (int(round(x * s)), int(round(y * s))),
                      (int(round((x + w) * s)), int(round((y + h) * s))), colour, t)

    rect(small, gt_box, (0, 255, 0), scale, 1)
    rect(small, pred_box, (255, 0, 0), scale, 1)
    fh, fw = frame.shape[:2]
    cx = int(pred_box[0] + pred_box[2] / 2)
    cy = int(pred_box[1] + pred_box[3] / 2)
    x0 = min(max(cx - inset // 2, 0), max(fw - inset, 0))
    y0 = min(max(cy - inset // 2, 0), max(fh - inset, 0))
    crop = frame[y0:y0 + inset, x0:x0 + inset].copy()
    rect(crop, (gt_box[0] - x0, gt_box[1] - y0, gt_box[2], gt_box[3]), (0, 255, 0), 1.0, 1)
    rect(crop, (pred_box[0] - x0, pred_box[1] - y0, pred_box[2], pred_box[3]), (255, 0, 0), 1.0, 1)
    ch, cw = crop.shape[:2]
    if ch <= small.shape[0] and cw <= small.shape[1]:
        small[:ch, :cw] = crop
        cv2.rectangle(small, (0, 0), (cw - 1, ch - 1), (255, 255, 255), 1)
    return small


def annotate_video(video_dir, scene, boxes, gif_path, scale=0.25):
    """Mark the ground truth (green) and the tracker's box (red, thin) on the
    downscaled output frames the RTL drew its own box on, and make a GIF."""
    from PIL import Image
    files = sorted(pathlib.Path(video_dir).glob("out_*.png"))
    images = []
    for f in files:
        k = int(f.stem.split("_")[1])
        img = cv2.cvtColor(cv2.imread(str(f)), cv2.COLOR_BGR2RGB)
        for box, colour in ((scene.box(k), (0, 255, 0)), (boxes[k], (255, 0, 0))):
            x, y, w, h = (v * scale for v in box)
            cv2.rectangle(img, (int(x) - 2, int(y) - 2), (int(x + w) + 2, int(y + h) + 2), colour, 1)
        cv2.putText(img, f"frame {k}", (8, 20), cv2.FONT_HERSHEY_SIMPLEX, 0.6, (255, 255, 255), 1)
        cv2.imwrite(str(f.with_name(f"annotated_{k:03d}.png")), cv2.cvtColor(img, cv2.COLOR_RGB2BGR))
        images.append(Image.fromarray(img))
    if images:
        images[0].save(gif_path, save_all=True, append_images=images[1:], duration=400, loop=0)
    return len(images)


def plot_trajectory(positions, gt, path, title):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    pos = np.asarray(positions, dtype=np.float64)
    g = np.asarray(gt, dtype=np.float64)
    gc = g[:, :2] + g[:, 2:] / 2
    fig, ax = plt.subplots(1, 2, figsize=(11, 4))
    ax[0].plot(gc[:, 0], gc[:, 1], "g-", label="ground truth")
    ax[0].plot(pos[:, 0], pos[:, 1], "r.--", ms=3, label="tracker")
    ax[0].invert_yaxis()
    ax[0].set_aspect("equal", adjustable="datalim")
    ax[0].set_xlabel("x (px)")
    ax[0].set_ylabel("y (px)")
    ax[0].legend()
    ax[0].set_title(title)
    err = np.hypot(*(pos - gc).T)
    ax[1].plot(err, "b-")
    ax[1].axhline(20, color="k", ls=":", label="20 px")
    ax[1].set_xlabel("frame")
    ax[1].set_ylabel("centre error (px)")
    ax[1].legend()
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def run_model(scene, frames, progress=True):
    """Bit-exact model over ``frames`` frames of ``scene``.

    Returns
    -------
    dict with ``positions``, ``boxes``, ``steps`` (per-frame peak/PSR/update),
    ``seconds`` (tracker time only) and ``last_frame``.
    """
    from tqdm import tqdm
    trk = FixedTracker(**TRACKER_SETTINGS)
    f0 = scene.frame(0)
    trk.init(f0, scene.box(0))
    positions = [list(trk.pos)]
    boxes = [list(box_at(*trk.pos, trk.box_now()))]
    steps = [dict(peak=None, psr=None, updated=None)]
    spent = 0.0
    frame = f0
    for k in tqdm(range(1, frames), desc="model", unit="frame", disable=not progress):
        frame = scene.frame(k)
        t0 = time.perf_counter()
        r = trk.step(frame)
        spent += time.perf_counter() - t0
        positions.append([r.cx, r.cy])
        boxes.append(list(box_at(r.cx, r.cy, trk.box_now())))
        steps.append(dict(peak=r.peak, psr=r.psr, updated=r.updated))
    return dict(positions=positions, boxes=boxes, steps=steps, seconds=spent, last_frame=frame,
                flags=trk.flags.as_dict())


def _fail(message):
    """One line on stderr and exit status 2, as argparse does for a bad option."""
    print(f"python -m sim.run: error: {message}", file=sys.stderr)
    raise SystemExit(2)


def _writable_dir(path):
    """``path`` as a directory we can write into, or :func:`_fail` saying why not."""
    out = pathlib.Path(path)
    try:
        out.mkdir(parents=True, exist_ok=True)
        probe = out / ".write-test"
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as e:
        _fail(f"--out {path}: cannot write there ({e.strerror or e})")
    return out


def main(argv=None):
    from .scenes import DEFAULT_SEQUENCE, SUITE, get_scene
    ap = argparse.ArgumentParser(description="Run a synthetic sequence through the tracker.")
    ap.add_argument("--sequence", default=DEFAULT_SEQUENCE, help=f"one of {sorted(SUITE)}")
    ap.add_argument("--frames", type=int, default=None,
                    help="frames of the sequence to run: frame 0 initialises, the rest are "
                         "tracked (default: 30 on the model, 9 on the RTL)")
    ap.add_argument("--backend", default="model", choices=BACKENDS)
    ap.add_argument("--out", default="build/sim")
    ap.add_argument("--width", type=int, default=None)
    ap.add_argument("--height", type=int, default=None)
    ap.add_argument("--no-progress", action="store_true")
    a = ap.parse_args(argv)
    if a.frames is not None and a.frames < 2:
        _fail(f"--frames {a.frames}: need at least 2 (one to initialise, one to track)")
    over = {k: v for k, v in (("width", a.width), ("height", a.height)) if v is not None}
    try:
        scene = get_scene(a.sequence, **over)
    except (TypeError, ValueError) as e:
        _fail(str(e))
    frames = min(a.frames or (30 if a.backend == "model" else 9), len(scene))
    if a.backend != "model":
        from .cosim.rtl_run import check_frame_size
        try:
            check_frame_size(scene.config.width, scene.config.height)
        except ValueError as e:
            _fail(str(e))
    out = _writable_dir(a.out)
    t0 = time.perf_counter()
    if a.backend == "model":
        res = run_model(scene, frames, progress=not a.no_progress)
        mismatches = None
        cycles = None
    else:
        if a.backend == "verilator":
            from .cosim.cxx_run import run_rtl_cxx
            res = run_rtl_cxx(scene, frames, out=out, progress=not a.no_progress,
                              tracker=TRACKER_SETTINGS)
        else:
            from .cosim.rtl_run import run_rtl
            res = run_rtl(scene, frames, simulator=COCOTB_SIMULATORS[a.backend], out=out,
                          progress=not a.no_progress, tracker=TRACKER_SETTINGS)
        mismatches = res["mismatches"]
        cycles = res["cycles_per_frame"]
        annotate_video(out / "video", scene, res["boxes"], out / "video.gif")
    wall = time.perf_counter() - t0
    psr_one = FixedParams().psr_scale         # PSR registers are unsigned Q.psr_frac
    gt = scene.boxes()[:frames]
    ev = evaluate(res["boxes"], gt, res["seconds"])
    report = dict(
        backend=a.backend,
        sequence=scene.config.name,
        attributes=list(scene.attributes),
        width=scene.config.width,
        height=scene.config.height,
        frames=frames,
        positions=res["positions"],
        boxes=res["boxes"],
        ground_truth=[[float(v) for v in b] for b in gt],
        center_error_px=ev["center_error_px"],
        mean_center_error_px=ev["mean_center_error"],
        precision_20=ev["precision_20"],
        auc=ev["auc"],
        rtl_model_mismatches=mismatches,
        cycles_per_frame=cycles,
        psr=[s["psr"] / psr_one if s["psr"] is not None else None for s in res["steps"]],
        updated=[s["updated"] for s in res["steps"]],
        flags=res.get("flags"),
        tracker_fps=ev["fps"],
        wall_s=wall,
    )
    (out / "report.json").write_text(json.dumps(report, indent=1))
    last = annotate(res["last_frame"], res["boxes"][-1], gt[-1])
    cv2.imwrite(str(out / "last_frame.png"), cv2.cvtColor(last, cv2.COLOR_RGB2BGR))
    plot_trajectory(res["positions"], gt, out / "trajectory.png",
                    f"{scene.config.name} ({a.backend})")
    print(f"{scene.config.name}: {frames} frames {scene.config.width}x{scene.config.height}, "
          f"backend {a.backend}: P@20 {ev['precision_20']:.3f}, AUC {ev['auc']:.3f}, "
          f"mean centre error {ev['mean_center_error']:.2f} px"
          + (f", RTL/model mismatches {mismatches}" if mismatches is not None else "")
          + f"; wrote {out}/report.json")
    return report


if __name__ == "__main__":
    sys.exit(0 if main() else 1)
