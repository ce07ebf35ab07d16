# SPDX-License-Identifier: BSD-2-Clause
"""Invariant 4: after a clean initialisation the tracker tracks again,
frame by frame equal to the bit-exact model.

What the PS does after whatever the program left (``docs/recovery.md``):
``sw_ps.driver.recover()``; the clean video until FRAME_SIZE reads its size
with STATUS.in_sync; ``recover()`` again (the size change, if any, flags);
``initialise()`` on the first clean frame and ``start_tracking()``; then
each tracked frame is sent after the previous result has been read, as
``sim/cosim/system_tb.py``'s ``system_track`` does, and its position, peak
and PSR compared with :class:`sim.model.FixedTracker` (with the grey
weights the program left in GREY_WEIGHTS, which the driver does not
touch). The output video of these frames is pinned exactly: no box on the
frames after the soft reset, the box at INIT_POS on the capture frame if
CONTROL.box_en is set, at the previous result on every tracked frame.
"""

from sim.cosim.checks import BOX_THICKNESS
from sim.model import FixedTracker
from sw_ps import driver
from sw_ps.init import InitConfig
from sw_ps.ops import DriverError
from .video import scene_frames
from .video_check import BoxChoice

__all__ = ["clean_phase"]


def _learn_size(run, frame0, spec, off):
    """Clean frames until FRAME_SIZE is the clean size and in sync (at most 3)."""
    for _ in range(3):
        run.push_frame(frame0, off)
        run.wait_video()
        fs, st = run.read("FRAME_SIZE"), run.read("STATUS")
        if (fs["width"], fs["height"]) == (spec.w, spec.h) and st["in_sync"]:
            return
    raise DriverError(f"FRAME_SIZE reads {fs} after 3 clean {spec.w}x{spec.h} frames")


def _model(run, frames, spec):
    g = run.read("GREY_WEIGHTS")
    model = FixedTracker(run.params, init_config=InitConfig(seed=spec.seed),
                         grey_weights=(g["r"], g["g"], g["b"]))
    model.init(frames[0], spec.box)
    return model


def _track(run, model, frames, spec, box, colour, res):
    """The tracked frames, each against the model; the box pinned at the last result."""
    prev = model.pos
    for k in range(1, len(frames)):
        run.push_frame(frames[k], BoxChoice("on", [box], [colour], [(*prev, True)]))
        r = run.run_seq(driver.read_result())
        m = model.step(frames[k])
        got = [int(v) for v in (r.cx, r.cy, r.peak, r.psr)]
        want = [int(v) for v in (m.cx, m.cy, m.peak, m.psr)]
        ok = got == want
        res["steps"].append(dict(frame=k, rtl=got, model=want, match=ok))
        if not ok:
            res["mismatches"] += 1
            run.fail("model", f"clean frame {k}: RTL (x, y, peak, psr) {got}, model {want}")
        prev = (r.cx, r.cy)


def clean_phase(run):
    """Recover, initialise and track ``run.prog.clean.frames`` frames.

    Returns
    -------
    dict
        ``steps`` (per tracked frame: RTL and model ``[x, y, peak, psr]``),
        ``mismatches`` (frames, patch and driver errors counted once each),
        ``error`` (the driver's, or None).
    """
    spec = run.prog.clean
    frames = scene_frames(spec.seed, spec.w, spec.h, spec.frames + 1, spec.box)
    res = dict(steps=[], mismatches=0, error=None)
    run.isr_on = False
    if run.sim.irq():
        run.service()          # what the handler had not seen yet
    off = BoxChoice("off", [], [], [])
    try:
        run.run_seq(driver.recover())
        _learn_size(run, frames[0], spec, off)
        run.run_seq(driver.recover())
        model = _model(run, frames, spec)
        ctrl, c = run.read("CONTROL"), run.read("BOX_COLOUR")
        colour = (c["r"], c["g"], c["b"])
        x0, y0 = model.pos
        bw, bh = int(spec.box[2]), int(spec.box[3])
        box = (bw, bh, BOX_THICKNESS)
        cap = BoxChoice("on" if ctrl["box_en"] else "off", [box], [colour], [(x0, y0, True)])
        run.clean_feed = (frames[0], cap)
        patch, _ = run.run_seq(driver.initialise(x0, y0, bw, bh, run.params,
                                                 InitConfig(seed=spec.seed), BOX_THICKNESS))
        run.clean_feed = None
        bad = int((patch != model.patch(frames[0], x0, y0)).sum())
        if bad:
            res["mismatches"] += 1
            run.fail("model", f"clean patch: {bad} bytes differ from the model's")
        run.wait_video()       # a capture frame sent twice must be gone before tracking
        run.run_seq(driver.start_tracking(model.psr_threshold_q))
        _track(run, model, frames, spec, box, colour, res)
    except DriverError as e:
        res["error"] = str(e)
        res["mismatches"] += 1
        # a command the PL never answered is a hang too
        run.fail("hang" if "no interrupt" in str(e) else "model", f"clean initialisation: {e}")
    finally:
        run.clean_feed = None
    return res
