# SPDX-License-Identifier: BSD-2-Clause
"""The fuzz video: frames as beats, and the front end's framing as the
video checker needs it.

* :func:`frame_beats`: one :class:`~sim.fuzz.program.FrameSpec` as the
  harness's source beats (12 bytes, most significant first; flags bit 0
  ``tuser``, bit 1 ``tlast``; idle clocks before each beat), its broken
  framing applied;
* :func:`scene_frames`: the clean re-initialisation's frames, a textured
  target moving over a smooth background;
* :func:`framing`: which accepted input beats the box may be drawn on, from
  the framing rules of ``docs/stream.md`` ("Framing, errors and
  resynchronisation"), per start-of-frame segment.
"""

from dataclasses import dataclass

import numpy as np

from rtl.spec import timing
from rtl.spec.params import BUILD_MAX_HEIGHT, BUILD_MAX_WIDTH
from sim.video_io import frame_to_tb_bytes

__all__ = ["frame_beats", "rgb_beats", "scene_frames", "framing", "Segment", "NOT_DRAWN",
           "EXACT", "LOOSE"]

PPC = timing.PIXELS_PER_CLOCK
BEAT = 12
#: Beat classes of :func:`framing`: the box is never drawn there; drawn
#: exactly as latched (an in-sync beat of a frame); may or may not be drawn
#: (a few beats around the beat where the front end detects a framing error).
NOT_DRAWN, EXACT, LOOSE = 0, 1, 2
#: Beats either side of a framing error that are LOOSE (the checker does not
#: pin down in which pipeline clock the front end drops sync).
_ERR_MARGIN = 3
TUSER, TLAST = 1, 2


def rgb_beats(frame, hidle=0, vidle=0):
    """``(data, flags, idle)`` of a well-formed RGB frame."""
    h, w = frame.shape[:2]
    per_line = w // PPC
    data = np.frombuffer(frame_to_tb_bytes(frame), np.uint8).reshape(-1, BEAT).copy()
    flags = np.zeros(h * per_line, np.uint8)
    flags[0] = TUSER
    flags[per_line - 1::per_line] |= TLAST
    return data, flags, _idle(flags, hidle, vidle)


def _idle(flags, hidle, vidle):
    """Idle clocks: ``hidle`` before every line (after each tlast), ``vidle`` more first."""
    idle = np.zeros(len(flags), np.uint32)
    if len(flags) == 0:
        return idle
    idle[1:][(flags[:-1] & TLAST) != 0] = hidle
    idle[0] = hidle + vidle
    return idle


def _random_beats(rng, n):
    return rng.integers(0, 256, (n, BEAT), dtype=np.uint8)


def _line_end(line, per_line):
    """Index of the last beat of line ``line`` of a well-formed frame."""
    return (line + 1) * per_line - 1


def _defect(data, flags, spec, rng):
    """Apply ``spec.defect``; returns the new ``(data, flags)``."""
    per_line, h = spec.w // PPC, spec.h
    n_beats = len(flags)
    line, beat, n = (tuple(spec.darg) + (0, 0, 1))[:3]
    line %= h
    beat %= per_line
    d = spec.defect
    if d == "short_line" and (h < 2 or per_line < 2):
        d = "truncate"
    if d == "extra_tlast" and per_line < 2:
        d = "no_tlast"
    if d in ("extra_tuser", "truncate") and n_beats < 2:
        d = "no_tuser"
    if d == "short_line":
        end = _line_end(max(1, line), per_line)
        cut = min(n, per_line - 1)
        keep = np.ones(n_beats, bool)
        keep[end - cut + 1:end + 1] = False
        flags = flags.copy()
        flags[end - cut] |= TLAST
        return data[keep], flags[keep]
    if d == "long_line":
        end = _line_end(line, per_line)
        extra_f = np.zeros(n, np.uint8)
        flags = flags.copy()
        flags[end] &= 0xFF ^ TLAST
        extra_f[-1] = TLAST
        return (np.concatenate([data[:end + 1], _random_beats(rng, n), data[end + 1:]]),
                np.concatenate([flags[:end + 1], extra_f, flags[end + 1:]]))
    flags = flags.copy()
    if d == "no_tlast":
        flags[_line_end(line, per_line)] &= 0xFF ^ TLAST
    elif d == "extra_tlast":
        flags[line * per_line + min(beat, per_line - 2)] |= TLAST
    elif d == "no_tuser":
        flags[0] &= 0xFF ^ TUSER
    elif d == "extra_tuser":
        flags[max(1, (line * per_line + beat) % n_beats)] |= TUSER
    elif d == "truncate":
        j = max(1, (line * per_line + beat) % n_beats)
        return data[:j], flags[:j]
    elif d == "extra_lines":
        ef = np.zeros(n * per_line, np.uint8)
        ef[per_line - 1::per_line] = TLAST
        return np.concatenate([data, _random_beats(rng, n * per_line)]), np.concatenate([flags, ef])
    else:
        raise ValueError(f"unknown defect {spec.defect!r}")
    return data, flags


def frame_beats(spec):
    """The source beats of one frame spec: ``(data (n, 12) uint8, flags, idle)``."""
    rng = np.random.default_rng([spec.seed, spec.w, spec.h])
    frame = rng.integers(0, 256, (spec.h, spec.w, 3), dtype=np.uint8)
    data, flags, _ = rgb_beats(frame)
    if spec.defect:
        data, flags = _defect(data, flags, spec, rng)
    return np.ascontiguousarray(data), flags, _idle(flags, spec.hidle, spec.vidle)


def scene_frames(seed, w, h, n, box):
    """``n`` RGB frames: a smooth random background, a textured target of
    the box's size starting at the box and moving a few pixels a frame."""
    rng = np.random.default_rng([seed, 7])
    lo = rng.integers(0, 256, (h // 8 + 2, w // 8 + 2, 3)).astype(np.uint8)
    bg = np.kron(lo, np.ones((8, 8, 1), np.uint8))[:h, :w]
    x, y, bw, bh = box
    tgt = rng.integers(0, 256, (bh, bw, 3), dtype=np.uint8)
    vx, vy = (int(v) for v in rng.integers(-3, 4, 2))
    out = []
    for _ in range(n):
        f = bg.copy()
        f[y:y + bh, x:x + bw] = tgt[:min(bh, h - y), :min(bw, w - x)]
        out.append(f)
        x = int(np.clip(x + vx, 0, max(0, w - bw)))
        y = int(np.clip(y + vy, 0, max(0, h - bh)))
    return out


# -- the front end's framing ------------------------------------------------------------


@dataclass
class Segment:
    """The accepted beats ``[start, end)`` from one ``tuser`` beat (or from
    the stream's start or a hard reset, ``sof`` False) to the next.

    ``w0`` is the width in beats its line 0 defines (the coordinates of its
    beats are ``divmod(i - start, w0)``); ``ordinal`` the index of its
    ``tuser`` beat among all accepted ones (the harness's ``sof_cycles``);
    ``size`` the ``(width, height)`` in pixels if the frame completed
    (``frame_w``/``frame_h`` then hold it); ``error`` the index of the beat
    where the front end drops sync, if it does.
    """
    start: int
    end: int
    sof: bool
    w0: int = 1
    ordinal: int = -1
    size: tuple = None
    error: int = None


def _lines(tl, n, h_exp, max_w, max_h):
    """Walk the lines of a frame that starts in sync at beat 0 of ``n``
    beats, ``tl`` the sorted relative indices of its tlast beats.

    Returns ``(err, w0, lines, boundary)``: the relative index of the first
    framing error (None), line 0's width in beats (None if line 0 does not
    end), the number of whole lines, and whether the beats end on a line
    boundary.
    """
    if len(tl) == 0 or tl[0] >= max_w:
        return (max_w - 1 if n >= max_w else None), None, 0, False
    w0 = int(tl[0]) + 1
    y, ls = 1, w0
    while ls < n:
        if y == (h_exp if h_exp is not None else max_h):
            return ls, w0, y, True          # a beat after the last line: missing SOF
        k = np.searchsorted(tl, ls)
        tn = int(tl[k]) if k < len(tl) else None
        last = ls + w0 - 1
        if tn is not None and tn < last:
            return tn, w0, y, False          # early tlast
        if last >= n:
            return None, w0, y, False         # the frame is cut in mid-line
        if tn != last:
            return last, w0, y, False        # late tlast
        y, ls = y + 1, ls + w0
    return None, w0, y, True


def framing(flags, resets=(), max_w=BUILD_MAX_WIDTH // PPC, max_h=BUILD_MAX_HEIGHT):
    """Segments and beat classes of an accepted input stream.

    Parameters
    ----------
    flags : ndarray of uint8
        ``tuser``/``tlast`` of every accepted beat, in order.
    resets : sequence of int
        Indices of the first beat accepted after each hard reset (the front
        end starts out of sync there, the next frame's height unknown).
    max_w, max_h : int
        The front end's limits (beats a line, lines a frame).

    Returns
    -------
    segments : list of Segment
    cls : ndarray of uint8
        :data:`NOT_DRAWN`, :data:`EXACT` or :data:`LOOSE` for every beat.
    """
    n = len(flags)
    cls = np.zeros(n, np.uint8)
    tusers = np.flatnonzero(flags & TUSER)
    tlasts = np.flatnonzero(flags & TLAST)
    cuts = sorted(set(int(t) for t in tusers) | {int(r) for r in resets if 0 <= r < n} | {0})
    reset_set = set(int(r) for r in resets)
    tuser_set = set(int(t) for t in tusers)
    segs, h_exp = [], None
    for k, s in enumerate(cuts):
        e = cuts[k + 1] if k + 1 < len(cuts) else n
        if s in reset_set:
            h_exp = None
        if s not in tuser_set:
            segs.append(Segment(s, e, False))
            continue
        lo, hi = np.searchsorted(tlasts, [s, e])
        err, w0, lines, boundary = _lines(tlasts[lo:hi] - s, e - s, h_exp, max_w, max_h)
        seg = Segment(s, e, True, w0 or max(1, e - s), int(np.searchsorted(tusers, s)),
                      error=None if err is None else s + err)
        next_is_sof = e < n and e in tuser_set and e not in reset_set
        known_done = (h_exp is not None and w0 is not None and lines >= h_exp
                      and (err is None or err >= h_exp * w0))
        unknown_done = h_exp is None and err is None and boundary and lines >= 1 and next_is_sof
        if w0 and (known_done or unknown_done):
            seg.size = (w0 * PPC, h_exp if known_done else lines)
        h_exp = seg.size[1] if (seg.size and err is None and boundary) else None
        if h_exp is not None and not next_is_sof and e < n:
            h_exp = None
        if err is None:
            cls[s:e] = EXACT
        else:
            a, b = max(s, s + err - _ERR_MARGIN), min(e, s + err + _ERR_MARGIN + 1)
            cls[s:a] = EXACT
            cls[a:b] = LOOSE
        segs.append(seg)
    return segs, cls
