# SPDX-License-Identifier: BSD-2-Clause
"""The control-plane fuzz test of the emitted design (``sim/fuzz``, ``docs/fuzz.md``).

* the checkers on hand-made data, each shown to fail where it must (a check
  that cannot fail checks nothing): the framing model, the video checker,
  the command ledger, the coordinate check;
* the checkers on the real design, fed a corrupted run: a lost and a
  changed beat, a wrapped POSITION, a model that disagrees, a command that
  can never be answered;
* the directed programs of the defects of issue 12 on the emitted Verilog;
* a short fixed set of random programs (``make fuzz`` runs a thousand).

A failing program prints its seed and its op list; replay it with
``python -m sim.fuzz --seed N --programs 1 --budget 500000``.
"""

import types

import numpy as np
import pytest

from sim.fuzz import clean as fuzz_clean
from sim.fuzz import session
from sim.fuzz.directed import DIRECTED, directed_program
from sim.fuzz.ledger import Ledger
from sim.fuzz.program import FrameSpec, Write, command_word, generate
from sim.fuzz.runner import Runner
from sim.fuzz.video import EXACT, LOOSE, NOT_DRAWN, frame_beats, framing
from sim.fuzz.video_check import BoxChoice, check_video

#: The random programs of ``make test`` (``make fuzz`` runs seeds 1..1000).
SEEDS = (3, 7, 11, 15, 21, 42, 77, 101, 123, 2024)
BUDGET = 500_000


# -- the programs -------------------------------------------------------------------------


def test_programs_are_seeded_and_printable():
    a, b = generate(5), generate(5)
    assert a.as_dict() == b.as_dict() and a.as_dict() != generate(6).as_dict()
    text = a.describe()
    assert text.count("\n  op ") == len(a.ops) and text.count("\n  frame ") == len(a.frames)
    assert "seed 5" in text


def test_figures_add_up(capsys):
    from sim.fuzz.__main__ import print_figures, totals
    one = dict(ops=3, frames=4, clocks=1000, issued=2, answered=1, cancelled=1, hangs=0,
               wrapped=0, lost=0, changed=0, model_mismatches=0, lost_at_reset=0, box_frames=1,
               bram_checked=0, failures=[], name="1", seen={"frame_done": 1},
               by_category={k: 0 for k in session.CATEGORIES})
    bad = dict(one, name="2", hangs=1, failures=[dict(category="hang", message="x")],
               by_category=dict(one["by_category"], hang=1))
    t = totals([one, bad], 2.0)
    assert (t["programs"], t["ops"], t["hangs"], t["failed"]) == (2, 6, 1, ["2"])
    assert t["clocks_per_s"] == 1000.0 and t["seen"] == {"frame_done": 2}
    print_figures(t, "seeds 1..2")
    out = capsys.readouterr().out
    for label in ("programs run", "hangs", "wrapped coordinates", "lost beats / changed beats",
                  "model mismatches after re-initialisation", "clocks/s", "failed programs"):
        assert label in out


# -- the framing model -------------------------------------------------------------------


def _flags(*specs):
    return np.concatenate([frame_beats(s)[1] for s in specs])


GOOD = FrameSpec(16, 3)


def test_framing_of_good_frames():
    """The first frame (unknown height) completes at the next start of
    frame, the others at their last tlast; a cut frame never."""
    segs, cls = framing(_flags(GOOD, GOOD, GOOD))
    assert [(s.start, s.end, s.w0, s.size, s.error) for s in segs] == [
        (0, 12, 4, (16, 3), None), (12, 24, 4, (16, 3), None), (24, 36, 4, (16, 3), None)]
    assert (cls == EXACT).all()
    segs, _ = framing(_flags(GOOD)[:10])
    assert segs[0].size is None and segs[0].error is None


@pytest.mark.parametrize("defect, darg, error", [
    ("short_line", (1, 0, 2), 24 + 5),     # line 1 ends 2 beats early: tlast at its beat 1
    ("long_line", (1, 0, 2), 24 + 7),      # no tlast at the width of line 1
    ("no_tlast", (1, 0, 1), 24 + 7),
    ("extra_tlast", (1, 1, 1), 24 + 5),
    ("extra_lines", (0, 0, 1), 24 + 12),   # a beat after the last line of a known height
])
def test_framing_errors(defect, darg, error):
    segs, cls = framing(_flags(GOOD, GOOD, FrameSpec(16, 3, defect=defect, darg=darg), GOOD))
    bad = segs[2]
    assert bad.error == error
    assert (bad.size is None) == (defect != "extra_lines")   # complete before the extra line
    assert cls[error - 4] == EXACT and cls[error] == LOOSE
    assert (cls[error + 4:bad.end] == NOT_DRAWN).all()


def test_framing_height_known_or_not():
    """A taller frame after a complete one runs past the expected height (a
    missing start of frame); after an error the height is unknown and it is
    fine."""
    tall = FrameSpec(16, 5)
    segs, _ = framing(_flags(GOOD, GOOD, tall, GOOD))
    assert segs[2].error == 24 + 12
    segs, _ = framing(_flags(GOOD, FrameSpec(16, 3, defect="short_line", darg=(1, 0, 1)),
                             tall, GOOD))
    assert segs[2].error is None and segs[2].size == (16, 5)


def test_framing_missing_sof_and_reset():
    segs, cls = framing(_flags(GOOD, GOOD, FrameSpec(16, 3, defect="no_tuser"), GOOD))
    assert segs[1].error == 24 and (cls[28:36] == NOT_DRAWN).all()
    segs, cls = framing(_flags(GOOD, GOOD, GOOD), resets=[17])
    assert [s.sof for s in segs] == [True, True, False, True]
    assert (cls[17:24] == NOT_DRAWN).all() and segs[3].size is None


# -- the video checker --------------------------------------------------------------------


def _video(n_frames=3, w=16, h=8, seed=1):
    rng = np.random.default_rng(seed)
    frames = [rng.integers(0, 200, (h, w, 3), dtype=np.uint8) for _ in range(n_frames)]
    from sim.fuzz.video import rgb_beats
    parts = [rgb_beats(f) for f in frames]
    data = np.concatenate([p[0] for p in parts])
    flags = np.concatenate([p[1] for p in parts])
    return frames, data, flags


def _out(data):
    """The design's output bytes (least significant first) of input beats."""
    return np.ascontiguousarray(data[:, ::-1])


def _draw(out, k, per_frame, w, x, y, bw, bh, t, colour):
    """Paint the box on output frame ``k`` (G, B, R bytes)."""
    from rtl.stream.box_model import box_mask
    h = per_frame * 4 // w
    m = box_mask(w, h, x, y, bw, bh, t).reshape(-1)
    px = out[k * per_frame:(k + 1) * per_frame].reshape(-1, 3)
    px[m] = (colour[1], colour[2], colour[0])


RED = (255, 0, 0)


def _check(data, flags, out, choice, resets=()):
    segs, cls = framing(flags, [r["in_b"] for r in resets])
    sof = list(range(100, 100 + len(segs)))
    return check_video((data, flags), (out, flags.copy() if len(out) == len(flags) else
                                       flags[:len(out)]), list(resets), segs, cls, sof,
                       lambda seg, t: choice)


OFF = BoxChoice("off", [], [], [])
ON = BoxChoice("on", [(6, 4, 1)], [RED], [(5, 3, False), (9, 4, False)])


def test_video_identical_passes_and_box_is_found():
    _, data, flags = _video()
    out = _out(data)
    assert _check(data, flags, out, OFF).failures == []
    for k in range(3):
        _draw(out, k, 32, 16, 9, 4, 6, 4, 1, RED)
    rep = _check(data, flags, out, ON)
    assert rep.failures == [] and rep.box_frames == 3


@pytest.mark.parametrize("how", ["pixel", "lost", "flag", "off", "elsewhere", "partial", "colour"])
def test_video_checker_fails(how):
    """The video of the passing case above, each time spoilt in one way."""
    _, data, flags = _video()
    out = _out(data)
    for k in range(3):
        _draw(out, k, 32, 16, 9, 4, 6, 4, 1, RED)
    out_flags, choice = flags.copy(), ON
    if how == "pixel":
        out[40, 5] ^= 1                       # frame 1, line 2: not on the outline
    elif how == "lost":
        out, out_flags = np.delete(out, 50, axis=0), np.delete(out_flags, 50)
    elif how == "flag":
        out_flags[13] ^= 2
    elif how == "off":
        choice = OFF
    elif how == "elsewhere":
        choice = BoxChoice("on", [(6, 4, 1)], [RED], [(5, 3, False)])
    elif how == "partial":
        px = out[32:64].reshape(-1, 3)
        hit = np.flatnonzero((px == (0, 0, 255)).all(1))
        px[hit[0]] = _out(data)[32:64].reshape(-1, 3)[hit[0]]
    elif how == "colour":
        choice = BoxChoice("on", [(6, 4, 1)], [(0, 255, 0)], ON.positions)
    segs, cls = framing(flags)
    rep = check_video((data, flags), (out, out_flags), [], segs, cls, [0, 1, 2],
                      lambda s, t: choice)
    assert rep.failures, how
    assert rep.lost + rep.changed + rep.box_errors > 0


def test_video_box_must_be_drawn_when_on():
    _, data, flags = _video()
    rep = _check(data, flags, _out(data), ON)      # on, visible, not drawn
    assert rep.box_errors == 3


def test_video_wrapped_box_position():
    _, data, flags = _video()
    out = _out(data)
    _draw(out, 0, 32, 16, 17, 4, 6, 4, 1, RED)     # centre x = 17 > width 16
    rep = _check(data, flags, out, BoxChoice("on", [(6, 4, 1)], [RED], [(17, 4, False)]))
    assert rep.wrapped >= 1
    rep = _check(data, flags, out, BoxChoice("maybe", [(6, 4, 1)], [RED], [(17, 4, True)]))
    assert rep.wrapped == 0 and rep.failures == []
    # nothing visible: a centre outside fits as well as one inside, which wins
    rep = _check(data, flags, _out(data), BoxChoice("on", [(60, 60, 2)], [RED],
                                                    [(1534, 155, False), (6, 0, False)]))
    assert rep.wrapped == 0 and rep.failures == []


@pytest.mark.parametrize("lost, ok", [(0, True), (5, True), (6, False)])
def test_video_hard_reset_losses(lost, ok):
    _, data, flags = _video()
    out = np.delete(_out(data), range(40, 40 + lost), axis=0)
    resets = [dict(in_a=40 + lost, out_a=40, in_b=40 + lost, out_b=40)]
    segs, cls = framing(flags, [40 + lost])
    rep = check_video((data, flags), (out, np.delete(flags, range(40, 40 + lost))), resets,
                      segs, cls, [0, 1, 2], lambda s, t: OFF)
    assert (rep.failures == []) == ok and rep.lost_at_reset == lost


# -- the ledger ---------------------------------------------------------------------------


def test_ledger_answers_cancels_and_hangs():
    led = Ledger()
    led.command(10, dict(capture_patch=1))
    led.command(20, dict(h_from_ps=1))
    led.command(30, dict(start_at_init=1))
    led.event(40, "patch_done")
    led.busy_low(50)
    led.command(60, dict(capture_patch=1))
    led.command(70, dict(soft_reset=1, start_at_init=1))     # cancels h_from_ps and the capture
    led.control(80, 1)
    assert [c.state for c in led.cmds] == ["answered", "cancelled", "answered", "cancelled",
                                           "cancelled", "pending"]
    hangs = led.close(1000, before=900)
    assert [c.kind for c in hangs] == ["track"]
    f = led.figures()
    assert (f["issued"], f["answered"], f["cancelled"], f["hangs"]) == (6, 2, 3, 1)


def test_ledger_unexpected_and_split_answers():
    led = Ledger()
    led.event(5, "h_done")                      # nobody asked
    led.command(10, dict(h_from_ps=1))
    led.command(20, dict(h_from_ps=1))         # may be a second derive
    led.event(30, "h_done")
    led.event(40, "h_done")                     # the second derive: not unexpected
    led.event(50, "h_done")                     # one too many
    led.command(60, dict(h_from_ps=1))
    led.command(61, dict(h_from_ps=1))
    led.event(70, "h_done")                     # answers both
    led.command(80, dict(h_from_ps=1))
    led.event(90, "h_done")                     # may be the second of 60/61's...
    led.event(100, "h_done")                    # ... and this 80's: still two answers
    led.event(110, "h_done")                    # for three commands, one too many
    assert led.unexpected == [(5, "h_done"), (50, "h_done"), (110, "h_done")]


# -- the coordinate check -----------------------------------------------------------------


def test_positions_check_fails_on_a_wrap():
    run = types.SimpleNamespace(resets=[], init_raw=[(5, 1000, 48)], failures=[], ledger=Ledger(),
                                sizes=[(0, 160, 96)], pos_obs=[
                                    (10, 159, 95, "result"), (20, 1000, 48, "any"),
                                    (30, 8191, 4095, "any"), (40, 159, 95, "idle", 160, 96),
                                    (50, 160, 10, "idle", 160, 96), (60, 200, 10, "result")])
    sizes = session._Sizes(run, [], [])
    assert session._check_positions(run, sizes) == 3
    assert [m for c, m in run.failures if c == "wrap"][0].startswith("clock 30")


# -- on the emitted design ---------------------------------------------------------------------


@pytest.fixture(scope="module")
def lib(cxx_library):
    return cxx_library


def _fail_msg(res, prog):
    lines = [f"{f['category']}: {f['message']}" for f in res["failures"][:10]]
    return (f"program {res['name']} (seed {res['seed']}) failed; replay with "
            f"`python -m sim.fuzz --seed {res['seed']} --programs 1 --budget {BUDGET}`\n"
            + "\n".join(lines) + "\n" + prog.describe())


@pytest.mark.parametrize("name", list(DIRECTED))
def test_directed(lib, name):
    prog, expect = directed_program(name)
    res = session.run_program(prog, lib, inspect=expect)
    assert not res["failures"], _fail_msg(res, prog)
    assert res["inspect"] == [], f"{name}: {res['inspect']}\n{prog.describe()}"


@pytest.mark.parametrize("seed", SEEDS)
def test_random_program(lib, seed):
    prog = generate(seed, budget=BUDGET)
    res = session.run_program(prog, lib)
    assert not res["failures"], _fail_msg(res, prog)


def _base():
    return directed_program("init_pos_outside_frame")[0]


def test_catches_lost_and_changed_beats(lib, monkeypatch):
    real = Runner.outputs

    def corrupt(self):
        d, f = real(self)
        d = d.copy()
        d[1000, 0] ^= 0x40                  # a changed pixel
        return np.delete(d, 2000, axis=0), np.delete(f, 2000)   # a lost beat

    monkeypatch.setattr(Runner, "outputs", corrupt)
    res = session.run_program(_base(), lib)
    assert res["lost"] >= 1 and res["changed"] >= 1 and res["by_category"]["video"] >= 1


def test_catches_a_wrapped_position(lib, monkeypatch):
    real = Runner._observe

    def wrap(self, reg, f, t0):
        if reg == "POSITION" and f["x"] == 159:
            f = dict(f, x=(f["x"] - 160) % 8192)     # what a wrapped clamp would read
        return real(self, reg, f, t0)

    monkeypatch.setattr(Runner, "_observe", wrap)
    res = session.run_program(_base(), lib)
    assert res["wrapped"] >= 1


def test_catches_a_frame_count_the_framing_model_disagrees_with(lib, monkeypatch):
    real = Runner.read

    def one_more(self, reg):
        f = real(self, reg)
        return dict(f, count=f["count"] + 1) if reg == "FRAME_COUNT" else f

    monkeypatch.setattr(Runner, "read", one_more)
    res = session.run_program(_base(), lib)
    assert any("FRAME_COUNT" in f["message"] for f in res["failures"]), res["failures"]


def test_catches_a_model_mismatch(lib, monkeypatch):
    real = fuzz_clean._model

    def other_weights(run, frames, spec):
        m = real(run, frames, spec)
        m.grey_weights = (76, 150, 29)     # not what GREY_WEIGHTS holds
        return m

    monkeypatch.setattr(fuzz_clean, "_model", other_weights)
    res = session.run_program(_base(), lib)
    assert res["model_mismatches"] >= 1


def test_catches_a_hang(lib, monkeypatch):
    """A capture_patch with only broken video in the drain can never be
    answered: the drain's bound runs out and it is a hang."""
    monkeypatch.setattr(Runner, "_drain_frame",
                        lambda self: FrameSpec(64, 48, 4, 1000, defect="no_tuser"))
    prog = _base()
    prog.frames = []
    prog.ops = [Write(10, "COMMAND", command_word(start_at_init=1, capture_patch=1))]
    res = session.run_program(prog, lib)
    hangs = [f["message"] for f in res["failures"] if f["category"] == "hang"]
    assert any("capture_patch" in m for m in hangs), res["failures"]
