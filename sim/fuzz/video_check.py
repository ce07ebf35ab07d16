# SPDX-License-Identifier: BSD-2-Clause
"""Invariant 3: the video out is the video in plus the box.

Every accepted input beat leaves once, in order, with the same ``tuser``
and ``tlast``; the only beats that may be missing are the ones inside the
pipeline at a hard reset (``docs/stream.md``, "Reset": at most
:data:`MAX_LOST_AT_RESET`). Every pixel equals its input except the pixels
of one box outline per frame: the box the front end latched at the
frame's start of frame (:class:`BoxChoice` lists what it may have been:
BOX_SIZE and BOX_COLOUR around that clock, a position the tracker had),
drawn exactly on the frame's in-sync beats (:func:`sim.fuzz.video.framing`)
and nowhere else.
"""

from dataclasses import dataclass, field

import numpy as np

from .video import EXACT, LOOSE, NOT_DRAWN

__all__ = ["BoxChoice", "VideoReport", "delivery", "check_video", "MAX_LOST_AT_RESET"]

#: Beats a hard reset may lose: those inside the front end's pipeline
#: (``docs/stream.md``, "Reset": at most 5).
MAX_LOST_AT_RESET = 5
#: Candidate positions tried for a frame, most recent first.
_MAX_CANDIDATES = 200


@dataclass
class BoxChoice:
    """What one frame's box may be.

    ``state`` is ``"on"`` (it is drawn), ``"off"`` (it is not) or
    ``"maybe"``; ``params`` are ``(w, h, thickness_px)``, ``colours``
    ``(r, g, b)`` and ``positions`` ``(x, y, ok_outside)``, most recent
    first, where ``ok_outside`` says the position may lie outside this
    frame without being a wrapped coordinate.
    """
    state: str
    params: list
    colours: list
    positions: list


@dataclass
class VideoReport:
    """What :func:`check_video` found."""
    beats_in: int = 0
    beats_out: int = 0
    lost_at_reset: int = 0
    lost: int = 0
    changed: int = 0
    frames: int = 0
    box_frames: int = 0
    box_errors: int = 0
    wrapped: int = 0
    failures: list = field(default_factory=list)

    def fail(self, msg):
        if len(self.failures) < 20:
            self.failures.append(msg)


def delivery(n_in, resets):
    """Input index of every expected output beat, and the beats each hard
    reset lost.

    ``resets`` are dicts with ``out_b`` (output beats when ``aresetn`` rose
    again) and ``in_b`` (input beats accepted by then): the outputs up to
    ``out_b`` are the inputs in order, the next output is input ``in_b``.
    """
    parts, losses, cur_in, cur_out = [], [], 0, 0
    for r in resets:
        n = max(0, r["out_b"] - cur_out)
        parts.append(np.arange(cur_in, cur_in + n))
        losses.append(r["in_b"] - (cur_in + n))
        cur_in, cur_out = r["in_b"], r["out_b"]
    parts.append(np.arange(cur_in, n_in))
    return np.concatenate(parts).astype(np.int64), losses


def _outline(x, y, cand):
    """Pixels ``(x, y)`` on the outline of box ``cand = (bx, by, w, h, t)``."""
    bx, by, w, h, t = cand
    x0, y0 = bx - w // 2, by - h // 2
    x1, y1 = x0 + w, y0 + h
    outer = (x >= x0) & (x < x1) & (y >= y0) & (y < y1)
    inner = (x >= x0 + t) & (x < x1 - t) & (y >= y0 + t) & (y < y1 - t)
    return outer & ~inner


class _Frame:
    """The delivered beats of one segment, as pixels with coordinates."""

    def __init__(self, seg, in_px, out_px, chg, cls):
        n = len(chg)
        rel = np.arange(n)
        self.y = np.repeat(rel // seg.w0, 4).astype(np.int64)
        self.x = (np.repeat(rel % seg.w0, 4) * 4 + np.tile(np.arange(4), n)).astype(np.int64)
        self.inp = in_px.reshape(-1, 3)
        self.out = out_px.reshape(-1, 3)
        self.chg = chg.reshape(-1)
        c = np.repeat(cls, 4)
        self.exact, self.loose = c == EXACT, c == LOOSE
        self.width, self.lines = seg.w0 * 4, -(-n // seg.w0)
        if self.chg.any():
            ys, xs = self.y[self.chg], self.x[self.chg]
            self.bbox = (xs.min(), xs.max(), ys.min(), ys.max())
        else:
            self.bbox = None

    def fits(self, cand, colour):
        """The changed pixels are exactly box ``cand`` in ``colour``."""
        if self.bbox is not None:
            bx, by, w, h, _ = cand
            x0, y0 = bx - w // 2, by - h // 2
            if not (self.bbox[0] >= x0 and self.bbox[1] < x0 + w and self.bbox[2] >= y0
                    and self.bbox[3] < y0 + h):
                return False
        on = _outline(self.x, self.y, cand)
        differs = (self.inp != np.asarray(colour, np.uint8)).any(1)
        want = on & self.exact & differs
        if not np.array_equal(want, self.chg & self.exact):
            return False
        return not (self.chg & self.loose & ~on).any()


def _colour_of(fr):
    """The single colour of the changed pixels, or None if they differ."""
    vals = np.unique(fr.out[fr.chg], axis=0)
    return tuple(int(v) for v in vals[0]) if len(vals) == 1 else None


def _check_frame(fr, choice, rep, where):
    """One frame against its box choice; returns the accepted candidate or None."""
    changed = fr.bbox is not None
    if not changed and choice.state != "on":
        return None
    if changed and choice.state == "off":
        rep.fail(f"{where}: {int(fr.chg.sum())} pixels changed with the box off")
        return False
    # the beats carry a pixel as G, B, R (UG934), lowest byte first
    colours = [(int(g), int(b), int(r)) for r, g, b in choice.colours]
    if changed:
        c = _colour_of(fr)
        colours = [c] if c is not None and c in colours else []
    # of the boxes that fit, one that is no wrapped coordinate if there is
    # one (a large box on a small frame fits many centres)
    outside = None
    for colour in colours:
        for bw, bh, t in choice.params:
            for bx, by, ok_out in choice.positions[:_MAX_CANDIDATES]:
                if fr.fits((bx, by, bw, bh, t), colour):
                    if ok_out or (0 <= bx < fr.width and 0 <= by < fr.lines):
                        return (bx, by, True)
                    outside = outside or (bx, by, False)
    if outside is not None:
        return outside
    if not changed and choice.state == "on" and not choice.positions:
        return None
    rep.fail(f"{where}: {int(fr.chg.sum())} changed pixels (bbox {fr.bbox}) are no box of "
             f"{len(choice.params)} sizes x {len(choice.colours)} colours x "
             f"{len(choice.positions)} positions (state {choice.state})")
    return False


def _beats(rep, inp, out, resets, cls):
    """The beat-level part: counts, order, flags, changes where no box may
    be. Returns ``(idx, in_px, out_px, chg)`` for the frame checks."""
    (in_data, in_flags), (out_data, out_flags) = inp, out
    idx, losses = delivery(len(in_flags), resets)
    rep.lost_at_reset = int(sum(max(0, x) for x in losses))
    bad_resets = [x for x in losses if not 0 <= x <= MAX_LOST_AT_RESET]
    if bad_resets:
        rep.lost += int(sum(abs(x) for x in bad_resets))
        rep.fail(f"hard resets lost {losses} beats (at most {MAX_LOST_AT_RESET} each)")
    m = min(len(idx), len(out_flags))
    if len(idx) != len(out_flags):
        rep.lost += abs(len(idx) - len(out_flags))
        rep.fail(f"{len(out_flags)} beats out, {len(idx)} expected "
                 f"({len(in_flags)} accepted, {rep.lost_at_reset} lost at hard resets)")
    idx = idx[:m]
    in_px = in_data[idx][:, ::-1].reshape(m, 4, 3)
    out_px = out_data[:m].reshape(m, 4, 3)
    chg = (in_px != out_px).any(2)
    bad_flags = out_flags[:m] != in_flags[idx]
    stray = chg.any(1) & (cls[idx] == NOT_DRAWN)
    rep.changed += int((bad_flags | stray).sum())
    if bad_flags.any():
        rep.fail(f"{int(bad_flags.sum())} beats with other tuser/tlast, first at output beat "
                 f"{int(np.argmax(bad_flags))}")
    if stray.any():
        rep.fail(f"{int(stray.sum())} beats changed where no box is drawn, first at output beat "
                 f"{int(np.argmax(stray))} (input {int(idx[np.argmax(stray)])})")
    return idx, in_px, out_px, chg


def check_video(inp, out, resets, segments, cls, sof_cycles, choose, pinned=None):
    """Check the output video against the input (invariant 3).

    Parameters
    ----------
    inp, out : tuple of ndarray
        ``(data, flags)``: the accepted input beats (12 bytes, most
        significant first) and the output beats (least significant first).
    resets : list of dict
        The hard resets (:func:`delivery`).
    segments, cls
        :func:`sim.fuzz.video.framing` of the input flags.
    sof_cycles : list of int
        Clock at which each ``tuser`` beat was accepted.
    choose : callable
        ``choose(segment, t_sof) -> BoxChoice``.
    pinned : dict or None
        ``{segment start: BoxChoice}`` overriding ``choose``.

    Returns
    -------
    VideoReport
    """
    rep = VideoReport(beats_in=len(inp[1]), beats_out=len(out[1]))
    idx, in_px, out_px, chg = _beats(rep, inp, out, resets, cls)
    pinned = pinned or {}
    for seg in segments:
        if not seg.sof:
            continue
        lo, hi = np.searchsorted(idx, [seg.start, seg.end])
        if hi <= lo or idx[lo] != seg.start:
            continue
        rep.frames += 1
        t = sof_cycles[seg.ordinal] if seg.ordinal < len(sof_cycles) else None
        choice = pinned.get(seg.start) or choose(seg, t)
        if choice.state != "on" and not chg[lo:hi].any():
            continue
        fr = _Frame(seg, in_px[lo:hi], out_px[lo:hi], chg[lo:hi], cls[idx[lo:hi]])
        where = f"frame at input beat {seg.start} (SOF clock {t})"
        got = _check_frame(fr, choice, rep, where)
        if got is False:
            rep.box_errors += 1
            rep.changed += int(chg[lo:hi].any(1).sum())
        elif got is not None:
            rep.box_frames += int(fr.bbox is not None)
            bx, by, ok_out = got
            if not ok_out and not (0 <= bx < fr.width and 0 <= by < fr.lines):
                rep.wrapped += 1
                rep.fail(f"{where}: box drawn at ({bx}, {by}), outside the "
                         f"{fr.width}x{fr.lines} frame")
    return rep
