# SPDX-License-Identifier: BSD-2-Clause
"""One program from start to verdict: :func:`run_program`.

The phases are the :class:`~sim.fuzz.runner.Runner`'s (the ops, the drain,
:func:`~sim.fuzz.clean.clean_phase`, the video's end); the checks of the
whole run are here: the output video (:func:`sim.fuzz.video_check.check_video`,
with the box choices drawn from what the observer logged) and the
coordinates (invariant 2):

* a position read at a ``frame_done`` or a ``pos_clamped`` lies in a frame
  size in effect around then (the size the core clamped to);
* a position read while the core is idle (a poll's two STATUS reads with
  busy low, FRAME_SIZE the same before and after) lies in FRAME_SIZE;
* any position read is ``(0, 0)``, lies in a recent frame size or is an
  INIT_POS the PS wrote (loaded as is while the size is unknown);
* every box drawn is centred on a position the tracker had, inside its
  frame unless that position may legitimately lie outside.
"""

import bisect
import time
import traceback

from sw_ps import regs
from .clean import clean_phase
from .runner import POLL, T_BUSY, Hang, Runner
from .video import framing
from .video_check import BoxChoice, check_video

__all__ = ["run_program", "CATEGORIES"]

#: Failure categories, as the figures count them.
CATEGORIES = ("hang", "wrap", "video", "model", "bram", "bus", "lost", "unexpected", "error")
#: Clocks around a start of frame within which a register write may or may
#: not have been latched (AXI4-Lite write latency, the front end's stages).
_REG_SLACK = 16
#: Clocks after a start of frame within which a position observed may be
#: the one latched there (the interrupt handler's latency).
_POS_SLACK = 256
#: How far back a frame size counts as recent (a capture, its processing).
_SIZE_WINDOW = 2 * T_BUSY


def _values(tl, lo, hi):
    out = [v for t, v in tl if t <= lo][-1:]
    return out + [v for t, v in tl if lo < t <= hi]


class _Sizes:
    """Frame sizes in effect over time: FRAME_SIZE reads and the complete
    frames of the input (by their start of frame), kept as change points."""

    def __init__(self, run, segments, sof):
        tl = [(t, w, h) for t, w, h in run.sizes if w and h]
        tl += [(sof[s.ordinal], *s.size) for s in segments
               if s.size and 0 <= s.ordinal < len(sof)]
        self.t, self.wh = [], []
        for t, w, h in sorted(tl):
            if not self.wh or self.wh[-1] != (w, h):
                self.t.append(t)
                self.wh.append((w, h))

    def recent(self, t):
        lo = bisect.bisect_left(self.t, t - _SIZE_WINDOW)
        hi = bisect.bisect_right(self.t, t + _POS_SLACK)
        return set(self.wh[max(0, lo - 1):hi])

    def inside(self, t, x, y):
        return any(x < w and y < h for w, h in self.recent(t))


def _chooser(run, sizes):
    """``choose(segment, t_sof)`` for :func:`check_video` from the observer's logs."""
    reset_ts = [r["t"] for r in run.resets]

    def choose(seg, t):
        if t is None:
            return BoxChoice("maybe", [], [], [])
        lo, hi = t - _REG_SLACK, t + _REG_SLACK
        en = {regs.unpack("CONTROL", w)["box_en"] for w in _values(run.timeline["CONTROL"], lo, hi)}
        ok = set(_values(run.box_ok, lo, hi))
        state = ("on" if en == {1} and ok == {1} else
                 "off" if en == {0} or ok == {0} else "maybe")
        sizes_ = [regs.unpack("BOX_SIZE", w) for w in _values(run.timeline["BOX_SIZE"], lo, hi)]
        params = [(f["w"], f["h"], f["thickness"] + 1) for f in sizes_]
        colours = [(f["r"], f["g"], f["b"]) for f in
                   (regs.unpack("BOX_COLOUR", w)
                    for w in _values(run.timeline["BOX_COLOUR"], lo, hi))]
        since = max([r for r in reset_ts if r <= t], default=0)
        # positions the tracker had by then: INIT_POS written before the
        # start of frame, POSITION read up to the handler's latency after it
        inits = [(c, x, y) for c, x, y in run.init_raw if since <= c <= hi]
        reads = [(c, x, y) for c, x, y in run.positions if since <= c <= t + _POS_SLACK]
        raw = {(x, y) for c, x, y in inits}
        seen, pos = set(), []
        for c, x, y in sorted(inits + reads, reverse=True):
            if (x, y) not in seen:
                seen.add((x, y))
                pos.append((x, y, (x, y) in raw or sizes.inside(t, x, y)))
        return BoxChoice(state, params, colours, pos)

    return choose


def _check_positions(run, sizes):
    """Invariant 2 on every POSITION read; returns the count of wrapped ones."""
    wrapped = 0
    reset_ts = [r["t"] for r in run.resets]
    si = [c for c in run.ledger.cmds if c.kind == "start_at_init"]
    for t, x, y, kind, *wh in run.pos_obs:
        since = max([r for r in reset_ts if r <= t], default=0)
        init = (x, y) in {(a, b) for c, a, b in run.init_raw if since <= c <= t}
        if kind == "idle":
            ok = x < wh[0] and y < wh[1]
        elif kind == "result":
            # a start_at_init pending at the end of a pass loads INIT_POS
            # right after it, as is, if the core then goes straight on (a
            # derive): it is clamped only when the core is idle again
            pending = any(c.t < t and (c.t_done is None or c.t_done >= t - 4 * POLL) for c in si)
            ok = sizes.inside(t, x, y) or (init and pending)
        else:
            ok = (x, y) == (0, 0) or sizes.inside(t, x, y) or init
        if not ok:
            wrapped += 1
            where = f"FRAME_SIZE {wh}" if wh else f"recent sizes {sorted(sizes.recent(t))}"
            run.failures.append(("wrap", f"clock {t}: POSITION ({x}, {y}) read ({kind}) "
                                         f"outside the frame ({where})"))
    return wrapped


def _check_run(run):
    """The checks of the whole run; returns the video report and wrapped positions."""
    inp, out = run.inputs(), run.outputs()
    segs, cls = framing(inp[1], [r["in_b"] for r in run.resets])
    sof = run.sim.sof_cycles()
    sizes = _Sizes(run, segs, sof)
    rep = check_video(inp, out, run.resets, segs, cls, sof, _chooser(run, sizes), run.pinned)
    # the framing model against the design's own count of complete frames
    since = run.resets[-1]["in_b"] if run.resets else 0
    done = sum(1 for s in segs if s.size and s.start >= since)
    if run.frame_count is not None and run.frame_count != done:
        run.failures.append(("video", f"FRAME_COUNT reads {run.frame_count}, the framing "
                                      f"model counts {done} complete frames"))
    for msg in rep.failures:
        run.failures.append(("wrap" if "outside the" in msg else "video", msg))
    c = run.sim.counters()
    bad = c["stream_errors"] - run.stream_errors_at_reset
    if bad:
        run.failures.append(("video", f"{bad} AXI4-Stream rule violations on m_axis_video "
                                      f"(and {run.stream_errors_at_reset} in hard resets)"))
    return rep, _check_positions(run, sizes), c


def run_program(program, library, params=None, inspect=None):
    """Run one program and check it; returns its figures and failures (a dict).

    ``inspect(runner)``, if given, is called with the :class:`Runner` after
    the checks (its logs: ``events``, ``positions``, ``reads`` ...); what it
    returns is the result's ``inspect``.
    """
    t_wall = time.perf_counter()
    run = Runner(program, library, params)
    clean, checked = dict(steps=[], mismatches=0, error=None), True
    try:
        run.start()
        run.run_ops()
        run.drain()
        clean = clean_phase(run)
        run.wait_video()
        run.frame_count = run.read("FRAME_COUNT")["count"]
    except Hang as e:
        run.fail("hang", str(e))
        checked = False
    except Exception:   # the runner's own failure: report it with the program
        run.fail("error", traceback.format_exc(limit=6))
        checked = False
    rep, wrapped, c = _check_run(run) if checked else (None, 0, run.sim.counters())
    for t, cause in run.ledger.unexpected:
        run.failures.append(("unexpected", f"clock {t}: {cause} with no command asking for it"))
    led = run.ledger.figures()
    res = dict(seed=program.seed, name=program.name, ops=run.counts["ops"],
               frames=run.frames_pushed, clocks=c["cycles"], issued=led["issued"],
               answered=led["answered"], cancelled=led["cancelled"], hangs=0,
               wrapped=wrapped + (rep.wrapped if rep else 0),
               lost=rep.lost if rep else 0, changed=rep.changed if rep else 0,
               lost_at_reset=rep.lost_at_reset if rep else 0,
               box_frames=rep.box_frames if rep else 0,
               model_mismatches=clean["mismatches"], clean_steps=clean["steps"],
               polls=run.counts["polls"], isr=run.counts["isr"],
               bram_checked=run.counts["bram_checked"], wall_s=0.0)
    res["hangs"] = sum(cat == "hang" for cat, _ in run.failures)
    # what the design answered and flagged before the drain (the program's part)
    t_end = run.t_drain if run.t_drain is not None else c["cycles"]
    res["seen"] = {}
    for t, name in run.events:
        if t < t_end:
            res["seen"][name] = res["seen"].get(name, 0) + 1
    res["failures"] = [dict(category=cat, message=msg) for cat, msg in run.failures]
    res["by_category"] = {k: sum(cat == k for cat, _ in run.failures) for k in CATEGORIES}
    res["inspect"] = inspect(run) if inspect else None
    run.close()
    res["wall_s"] = time.perf_counter() - t_wall
    return res
