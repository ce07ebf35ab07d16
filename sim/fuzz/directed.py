# SPDX-License-Identifier: BSD-2-Clause
"""The control-plane defects of issue 12 as fuzz programs on the emitted
Verilog (the Amaranth-level tests are ``tests/rtl/test_control_plane.py``
and ``tests/rtl/test_soft_reset.py``).

Each entry of :data:`DIRECTED` is ``name -> (program, expect)``: the
program runs with every invariant of :func:`sim.fuzz.session.run_program`
checked, and ``expect(runner)`` returns what the defect's own rule found
wrong in the runner's logs (an empty list when the design keeps it).

1. ``tracking_before_first_frame``: INIT_POS, start_at_init and
   operate|track|update before the first beat of video: frames are tracked
   (``frame_done``), never an overrun for a frame of unknown size;
2. ``soft_reset_flowing_and_stalled``: soft resets while the video flows,
   one while the sink has stalled the path full, one in the same write as
   start_at_init, one during a patch capture: no beat lost or changed;
3. ``init_pos_outside_frame``: INIT_POS (1000, 48) on a 160-wide frame,
   start_at_init|capture_patch: ``pos_clamped``, the position (159, 48) and
   ``patch_done``, the patch the model's at (159, 48);
4. ``commands_while_busy``: h_from_ps during the patch copy is carried out
   (``h_done``); start_at_init during a tracking pass is not lost;
5. ``ps_write_refused``: a PS write to B while the core derives Hc is
   refused with FLAGS.ps_write_refused; the same write when idle lands.
"""

import numpy as np

from rtl.spec import layout
from rtl.spec.params import FixedParams
from sim.model import FixedTracker
from sw_ps import regs
from .program import AReset, Bram, CleanSpec, FrameSpec, Program, Read, Sink, Write, command_word
from .runner import patch_addrs

__all__ = ["DIRECTED", "directed_program", "frame_rgb"]

W, H = 160, 96
SEED = 12


def frame_rgb(spec):
    """The RGB content of a well-formed frame spec (as :func:`sim.fuzz.video.frame_beats`)."""
    rng = np.random.default_rng([spec.seed, spec.w, spec.h])
    return rng.integers(0, 256, (spec.h, spec.w, 3), dtype=np.uint8)


def _frames(n, vidle, w=W, h=H, hidle=0):
    return [FrameSpec(w, h, hidle, vidle, seed=SEED) for _ in range(n)]


def _pos(x, y):
    return regs.pack("INIT_POS", dict(x=x, y=y))


def _control(**f):
    return regs.pack("CONTROL", f)


def _at(items):
    """Ops from ``(clock, op_without_wait)`` pairs: the waits between them."""
    out, prev = [], 0
    for t, (cls, *args) in items:
        out.append(cls(max(0, t - prev), *args))
        prev = max(prev, t)
    return out


def _program(name, frames, ops):
    return Program(seed=SEED, frames=frames, ops=ops, name=name,
                   clean=CleanSpec(W, H, (60, 30, 32, 32), frames=2, seed=SEED))


def _events(run, name, lo=0, hi=None):
    hi = run.t_drain if hi is None else hi
    return [t for t, e in run.events if e == name and lo <= t <= hi]


# -- 1 ---------------------------------------------------------------------------------------


def _tracking_before_first_frame():
    ops = _at([(0, (Write, "INIT_POS", _pos(80, 60))),
               (0, (Write, "COMMAND", command_word(start_at_init=1))),
               (0, (Write, "CONTROL", _control(operate=1, track=1, update=1, box_en=1)))])

    def expect(run):
        bad = []
        t_ctrl = run.timeline["CONTROL"][1][0]
        if not run.sim.sof_cycles()[0] > t_ctrl:
            bad.append(f"the video started at clock {run.sim.sof_cycles()[0]}, before the "
                       f"tracking was commanded at {t_ctrl}")
        if len(_events(run, "frame_done")) < 2:
            bad.append(f"frame_done only at {_events(run, 'frame_done')}")
        if _events(run, "overrun"):
            bad.append(f"overrun flagged at {_events(run, 'overrun')}")
        return bad

    # frame 0 is of unknown size; frame 1 is decided at its first line (the
    # window's top row is 0), when the size has only just become known, so
    # frames 2.. are tracked
    frames = _frames(1, 2000, hidle=4) + _frames(4, 240_000, hidle=4)
    return _program("tracking_before_first_frame", frames, ops), expect


# -- 2 ---------------------------------------------------------------------------------------


def _soft_reset_flowing_and_stalled():
    soft = (Write, "COMMAND", command_word(soft_reset=1))
    ops = _at([(10, (Write, "INIT_POS", _pos(32, 24))),
               (10, (Write, "BOX_SIZE", regs.pack("BOX_SIZE", dict(w=20, h=16, thickness=1)))),
               (10, (Write, "COMMAND", command_word(start_at_init=1, capture_patch=1))),
               (10, (Write, "CONTROL", _control(operate=1, box_en=1))),
               (1500, soft), (2500, soft),
               (2600, (Write, "COMMAND", command_word(start_at_init=1))),
               (4000, (Sink, 1e-12)), (4400, soft), (4600, (Sink, 1.0)),
               (6000, (Write, "COMMAND", command_word(soft_reset=1, start_at_init=1))),
               (6100, (Write, "COMMAND", command_word(start_at_init=1, capture_patch=1))),
               (7000, (Write, "COMMAND", command_word(capture_patch=1))), (7700, soft),
               (9000, (Sink, 0.6)), (9500, soft), (10500, (AReset, 3)),
               (10600, (Write, "COMMAND", command_word(start_at_init=1))),
               (10700, (Write, "CONTROL", _control(operate=1, box_en=1))), (12000, soft)])

    def expect(run):
        bad = []
        softs = [(t, n) for t, b, n in run.cmd_log if b["soft_reset"]]
        if len(softs) < 7:
            bad.append(f"only {len(softs)} soft resets")
        if not any(n > 4 for t, n in softs):
            bad.append(f"no soft reset with beats stalled inside the design: {softs}")
        return bad

    return (_program("soft_reset_flowing_and_stalled", _frames(18, 200, 64, 48), ops),
            expect)


# -- 3 ---------------------------------------------------------------------------------------


def _init_pos_outside_frame():
    p = FixedParams()
    addrs = tuple(patch_addrs(p))
    ops = _at([(10, (Write, "INIT_POS", _pos(1000, 48))),
               (20, (Write, "COMMAND", command_word(start_at_init=1, capture_patch=1))),
               (50_000, (Bram, "patch", addrs))])
    frames = _frames(8, 3000, hidle=4)

    def expect(run):
        bad = []
        if not _events(run, "pos_clamped"):
            bad.append("no FLAGS.pos_clamped")
        if not _events(run, "patch_done"):
            bad.append("no patch_done")
        if not any((x, y) == (W - 1, 48) for t, x, y in run.positions):
            bad.append("POSITION never read (159, 48)")
        reads = [dict(zip(a, w)) for t, port, a, w in run.bram_reads if port == "patch"]
        if reads:
            got = layout.patch_from_words(reads[0].__getitem__, p)
            want = FixedTracker(p).patch(frame_rgb(frames[0]), W - 1, 48)
            if not np.array_equal(got, want):
                bad.append(f"patch: {int((got != want).sum())} bytes differ from the model's "
                           f"at ({W - 1}, 48)")
        else:
            bad.append("the patch was not read")
        return bad

    return _program("init_pos_outside_frame", frames, ops), expect


# -- 4 ---------------------------------------------------------------------------------------


def _commands_while_busy():
    # lines of 136 clocks (the capture never stalls the video): frame k
    # starts at about 3000 + 16 056 k. Frame 0 is of unknown size; frame 1
    # is captured (INIT_POS y = 80: top row 16) and its patch copied from
    # about clock 32 100 to 41 300; h_from_ps then waits, and its derive
    # keeps the core busy to about 185 000; the first frame after it (frame
    # 12, start of frame at about 195 700) is tracked from its big window's
    # end, about 208 700, to about 238 500 (one pass, no update): the second
    # read and start_at_init come in the middle of that
    ops = _at([(100, (Write, "INIT_POS", _pos(80, 80))),
               (100, (Write, "COMMAND", command_word(start_at_init=1, capture_patch=1))),
               (34_000, (Read, "STATUS")),
               (34_100, (Write, "COMMAND", command_word(h_from_ps=1))),
               (100_000, (Write, "CONTROL", _control(operate=1, track=1))),
               (224_000, (Read, "STATUS")),
               (224_010, (Write, "INIT_POS", _pos(30, 20))),
               (224_020, (Write, "COMMAND", command_word(start_at_init=1)))])

    def expect(run):
        bad = []
        busy = [(t, f["busy"]) for t, r, f in run.reads if r == "STATUS"]
        if [b for t, b in busy] != [1, 1]:
            bad.append(f"STATUS.busy before the commands read {busy}, not busy twice")
        patch, h = _events(run, "patch_done"), _events(run, "h_done")
        if not (patch and h and h[0] > patch[0]):
            bad.append(f"patch_done at {patch}, h_done at {h}")
        si = [t for t, b, n in run.cmd_log if b["start_at_init"] and t > 200_000]
        if not si or not any((o[1], o[2]) == (30, 20) and o[0] > si[0] for o in run.pos_obs):
            bad.append("POSITION never read (30, 20) after start_at_init")
        return bad

    return _program("commands_while_busy", _frames(22, 3000, hidle=96), ops), expect


# -- 5 ---------------------------------------------------------------------------------------


def _ps_write_refused():
    p = FixedParams()
    addr = layout.coef_address(5, 0, layout.PART_B, 1, p)
    ops = _at([(100, (Write, "COMMAND", command_word(h_from_ps=1))),
               (2000, (Read, "STATUS")),
               (2100, (Bram, "coef", (addr,), (0x12345678,), (0xF,))),
               (200_000, (Read, "STATUS")),
               (200_100, (Bram, "coef", (addr,), (0x0BADCAFE,), (0xF,))),
               (200_200, (Bram, "coef", (addr,)))])

    def expect(run):
        bad = []
        busy = [f["busy"] for t, r, f in run.reads if r == "STATUS"]
        if busy != [1, 0]:
            bad.append(f"STATUS.busy before the writes read {busy}, not [1, 0]")
        ref = _events(run, "ps_write_refused")
        if len(ref) != 1:
            bad.append(f"FLAGS.ps_write_refused seen at {ref}, once expected")
        words = [w for t, port, a, w in run.bram_reads if port == "coef"]
        if words != [[0x0BADCAFE]]:
            bad.append(f"B reads {words} after the idle write, not 0x0BADCAFE")
        if run.counts["bram_checked"] < 2:
            bad.append(f"only {run.counts['bram_checked']} BRAM writes checked")
        return bad

    return _program("ps_write_refused", _frames(3, 3000), ops), expect


#: The directed programs, by name: ``name -> builder() -> (program, expect)``.
DIRECTED = {
    "tracking_before_first_frame": _tracking_before_first_frame,
    "soft_reset_flowing_and_stalled": _soft_reset_flowing_and_stalled,
    "init_pos_outside_frame": _init_pos_outside_frame,
    "commands_while_busy": _commands_while_busy,
    "ps_write_refused": _ps_write_refused,
}


def directed_program(name):
    """``(program, expect)`` of directed program ``name``."""
    if name not in DIRECTED:
        raise ValueError(f"unknown directed program {name!r}; known: {', '.join(DIRECTED)}")
    return DIRECTED[name]()
