# SPDX-License-Identifier: BSD-2-Clause
"""Beat-level reference of :class:`rtl.stream.frontend.VideoFrontEnd`.

The numpy models (:mod:`rtl.stream.box_model`, :mod:`rtl.stream.grey_model`,
:mod:`rtl.stream.window_model`) say what a good frame becomes; this model adds
the protocol: framing, the error counters, resynchronisation, the latching of
the controls (at each start of frame, and the late, per-line latching of the
position and capture request up to the capture decision) and the
``first``/``last`` framing of the big-window stream, for any sequence of
beats, good or bad. It is the
executable form of ``docs/stream.md``; the regressions compare the gateware
against it beat by beat.

It works on accepted beats only: idle cycles and back-pressure do not change
what the front end computes, only when.
"""

import numpy as np

from ..spec.params import BUILD_MAX_HEIGHT, BUILD_MAX_WIDTH, FixedParams, check_grey_bits
from ..spec.regmap import ERROR_COUNTER_WIDTH, FRAMING_ERRORS
from .box_model import PPC, frame_to_beats, pack_pixel, unpack_pixel
from .grey_model import grey_model

__all__ = ["FrontEndModel", "CONTROL_FIELDS", "LINE_FIELDS", "ERROR_NAMES", "default_controls",
           "frame_lines", "flatten_lines", "window_top"]

#: Control inputs, all latched at every accepted start of frame.
CONTROL_FIELDS = ("grey_wr", "grey_wg", "grey_wb", "pos_x", "pos_y", "capture", "box_en",
                  "box_x", "box_y", "box_w", "box_h", "box_thick", "box_colour")
#: The controls re-latched at the first beat of every line of a frame until
#: its capture decision.
LINE_FIELDS = ("pos_x", "pos_y", "capture")
#: The error counters (:data:`rtl.spec.regmap.FRAMING_ERRORS`; the component's
#: ``err_<name>``).
ERROR_NAMES = tuple(FRAMING_ERRORS)
_ERR_MAX = (1 << ERROR_COUNTER_WIDTH) - 1


def default_controls(params=None, **kw):
    """A full control set: the register file's reset grey weights (those of
    ``params``, default :class:`FixedParams`), box off, the rest 0."""
    wr, wg, wb = (params or FixedParams()).grey_weights
    c = dict(grey_wr=wr, grey_wg=wg, grey_wb=wb, pos_x=0, pos_y=0, capture=0, box_en=0,
             box_x=0, box_y=0, box_w=0, box_h=0, box_thick=0, box_colour=0)
    unknown = sorted(set(kw) - set(c))
    if unknown:
        raise ValueError(f"unknown control(s) {unknown}; known: {list(c)}")
    c.update(kw)
    return c


def window_top(pos_y, win_h):
    """First in-frame row of the big window centred on row ``pos_y``: the
    line at which a frame's capture is decided."""
    return max(pos_y - win_h, 0)


def frame_lines(frame, sof=True):
    """Lines of ``(word, tuser)`` of an RGB frame; ``tuser`` on its first beat
    when ``sof``."""
    lines = [[(wd, 0) for wd in line] for line in frame_to_beats(frame)]
    if sof:
        lines[0][0] = (lines[0][0][0], 1)
    return lines


def flatten_lines(lines):
    """``(word, tuser, tlast)`` beats of lines of ``(word, tuser)``: ``tlast``
    on the last beat of every line."""
    return [(wd, u, int(k == len(line) - 1)) for line in lines for k, (wd, u) in enumerate(line)]


class FrontEndModel:
    """Reference of the front end's behaviour per accepted beat.

    Parameters
    ----------
    max_width, max_height, win_w, win_h, grey_bits : int
        As :class:`rtl.stream.frontend.VideoFrontEnd`.

    Attributes
    ----------
    pixels : list of tuple
        Big-window stream: ``(grey, col, row, in_win, first, last)`` per pixel.
    pixel_sof : list of int
        Per pixel, the number of the start of frame (from 0) of its frame.
    captures : list of dict
        One per capture begun: ``sof`` (number of its start of frame),
        ``line`` (where it was decided, its first row) and the decided
        ``pos_x``, ``pos_y``.
    decided : bool
        The capture of the current frame is decided (the position is fixed
        until the next start of frame).
    pending : bool
        The last pixel's ``last`` is not decided yet (the gateware holds such
        a pixel back until it is).
    aborts, dones : int
        ``big_abort`` and ``big_done`` pulses so far (a ``done`` counts when
        the last pixel is emitted).
    errors : dict
        The four saturating counters.
    frame_count, frame_w, frame_h, sofs, eofs : int
    in_sync : bool
    """

    def __init__(self, max_width=BUILD_MAX_WIDTH, max_height=BUILD_MAX_HEIGHT, win_w=64, win_h=64,
                 grey_bits=FixedParams.grey_bits):
        self.grey_bits = check_grey_bits(grey_bits)
        self.max_wb = max_width // PPC
        self.max_height = max_height
        self.win_w, self.win_h = win_w, win_h
        self.pixels = []
        self.pixel_sof = []     # per pixel: index of the start of frame of its capture
        self.captures = []
        self.aborts = 0
        self.dones = 0
        self.errors = {k: 0 for k in ERROR_NAMES}
        self.frame_count = self.frame_w = self.frame_h = 0
        self.sofs = self.eofs = 0
        self.reset()

    def reset(self):
        """The gateware's reset: out of sync, capture state and counters cleared."""
        self.in_sync = False
        self.xb = self.y = 0
        self.wb = None          # beats per line of this frame, known after line 0
        self.h_known = False
        self.h_exp = 0
        self.ctl = default_controls()
        self.decided = False
        self.live = self.started = self.pending = False
        self.errors = {k: 0 for k in ERROR_NAMES}
        self.frame_count = self.frame_w = self.frame_h = 0

    def clear_errors(self):
        self.errors = {k: 0 for k in ERROR_NAMES}

    def _err(self, name):
        self.errors[name] = min(_ERR_MAX, self.errors[name] + 1)

    def _complete(self, wb, h):
        self.frame_count = (self.frame_count + 1) & 0xFFFFFFFF
        self.frame_w, self.frame_h = wb * PPC, h
        self._eof = True

    def beat(self, data, tuser, tlast, controls=None):
        """Process one accepted beat; returns the output beat's data.

        ``controls`` holds the control inputs as they are while the beat is
        accepted. It is required on a ``tuser`` beat, with every name of
        :data:`CONTROL_FIELDS`: the values latched for the new frame. On the
        first beat of any other line of a frame whose capture is not decided
        yet, its :data:`LINE_FIELDS` are latched (other names are ignored);
        ``None`` there means they have not changed since they were last
        latched. On any other beat it is ignored.
        """
        abort = close = in_frame = frame_end = False
        # one eof pulse a beat, even when a 1-line frame of 1-beat lines
        # completes in the same beat as the frame before it
        self._eof = False
        if tuser:
            if controls is None:
                raise ValueError("a start of frame needs the control values to latch")
            missing = [k for k in CONTROL_FIELDS if k not in controls]
            if missing:
                raise ValueError(f"controls lack {missing}")
            self.sofs += 1
            if self.in_sync:
                at_end = self.y == (self.h_exp if self.h_known else self.max_height)
                if self.xb == 0 and self.y >= 1 and (at_end or not self.h_known):
                    close = True
                    if not self.h_known:
                        self._complete(self.wb, self.y)
                        self.h_exp, self.h_known = self.y, True
                else:
                    self._err("mid_sof")
                    abort = True
                    self.h_known = False
            self.in_sync = True
            self.xb, self.y, self.wb = 0, 0, None
            self.ctl = {k: int(controls[k]) for k in CONTROL_FIELDS}
        elif self.in_sync and self.y == (self.h_exp if self.h_known else self.max_height):
            self._err("missing_sof")
            abort = True
            self.in_sync = self.h_known = False

        xb, y = self.xb, self.y
        last_line = False
        if self.in_sync:
            err = None
            if y == 0:
                if not tlast and xb == self.max_wb - 1:
                    err = "late_tlast"
            elif tlast and xb != self.wb - 1:
                err = "early_tlast"
            elif not tlast and xb == self.wb - 1:
                err = "late_tlast"
            if err:
                self._err(err)
                abort = True
                self.in_sync = self.h_known = False
            else:
                in_frame = True
                last_line = self.h_known and y == self.h_exp - 1
                if tlast:
                    if y == 0:
                        self.wb = xb + 1
                    self.xb, self.y = 0, y + 1
                    if self.h_known and self.y == self.h_exp:
                        frame_end = True
                        self._complete(self.wb, self.y)
                else:
                    self.xb = xb + 1

        self.eofs += self._eof

        # -- late latching of the position and the capture decision --
        w, h = self.win_w, self.win_h
        start = False
        if tuser:
            self.decided = False
        if in_frame and xb == 0 and not self.decided:
            if not tuser and controls is not None:
                missing = [k for k in LINE_FIELDS if k not in controls]
                if missing:
                    raise ValueError(f"controls lack {missing}")
                self.ctl.update({k: int(controls[k]) for k in LINE_FIELDS})
            top = window_top(self.ctl["pos_y"], h)
            start = y == top and bool(self.ctl["capture"])
            self.decided = y >= top
            if start:
                self.captures.append(dict(sof=self.sofs - 1, line=y, pos_x=self.ctl["pos_x"],
                                          pos_y=self.ctl["pos_y"]))

        # -- the big-window capture --
        c = self.ctl
        kill = abort and self.live
        if close and self.pending:
            last = self.pixels[-1]
            self.pixels[-1] = last[:5] + (True,)
            self.dones += 1
            self.pending = False
        if kill:
            self.aborts += 1
            self.pending = False     # the held pixel leaves without last
        if tuser or abort:
            self.live = False
        if start:
            self.live, self.started = True, False
        lanes = [PPC * xb + p for p in range(PPC)]
        pix = [unpack_pixel((data >> (24 * p)) & 0xFFFFFF) for p in range(PPC)]
        if in_frame and self.live and c["pos_y"] - h <= y < c["pos_y"] + h:
            sel = [c["pos_x"] - w <= x < c["pos_x"] + w for x in lanes]
        else:
            sel = [False] * PPC
        if any(sel):
            weights = (c["grey_wr"], c["grey_wg"], c["grey_wb"])
            grey = grey_model(np.array(pix, dtype=np.uint8), weights, self.grey_bits)
            eol = tlast or lanes[-1] >= c["pos_x"] + w - 1
            final = eol and (y == c["pos_y"] + h - 1 or last_line)
            maybe = eol and not final and not self.h_known
            idx = [p for p in range(PPC) if sel[p]]
            ywin = c["pos_y"] - h // 2 <= y < c["pos_y"] + h // 2
            for k, p in enumerate(idx):
                x = lanes[p]
                in_win = ywin and c["pos_x"] - w // 2 <= x < c["pos_x"] + w // 2
                is_last = final and k == len(idx) - 1
                self.pixels.append((int(grey[p]), x - (c["pos_x"] - w), y - (c["pos_y"] - h),
                                    bool(in_win), not self.started and k == 0, is_last))
                self.pixel_sof.append(self.sofs - 1)
                self.dones += is_last
            self.started = True
            self.pending = maybe
            if final:
                self.live = False
        if frame_end:
            self.live = False

        # -- pass-through with the box --
        if not (in_frame and c["box_en"]):
            return data
        t = c["box_thick"] + 1
        x0, y0 = c["box_x"] - c["box_w"] // 2, c["box_y"] - c["box_h"] // 2
        x1, y1 = x0 + c["box_w"], y0 + c["box_h"]
        col = c["box_colour"]
        word = pack_pixel((col >> 16) & 0xFF, (col >> 8) & 0xFF, col & 0xFF)
        yo = y0 <= y < y1
        yi = y0 + t <= y < y1 - t
        out = data
        for p, x in enumerate(lanes):
            if yo and x0 <= x < x1 and not (yi and x0 + t <= x < x1 - t):
                out = (out & ~(0xFFFFFF << (24 * p))) | (word << (24 * p))
        return out

    def delivered(self):
        """The pixels the gateware has delivered once it has drained: all but
        a last pixel whose ``last`` is still undecided."""
        return self.pixels[:-1] if self.pending else list(self.pixels)
