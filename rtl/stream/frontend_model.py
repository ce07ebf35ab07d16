# SPDX-License-Identifier: BSD-2-Clause
"""Beat-level reference of :class:`rtl.stream.frontend.VideoFrontEnd`.

The numpy models (:mod:`rtl.stream.box_model`, :mod:`rtl.stream.grey_model`,
:mod:`rtl.stream.window_model`) say what a good frame becomes; this model adds
the protocol: framing, the error counters, resynchronisation, the latching of
the controls (at each start of frame, and the late, per-line latching of the
position, step and capture request up to the capture decision), the cells of
the sampling step (:mod:`rtl.stream.decim_model`: sums per line, per cell
row, and the partial cells at the frame's right and bottom edges) and the
``first``/``last`` framing of the big-window stream, for any sequence of
beats, good or bad. It is the executable form of ``docs/stream.md``; the
regressions compare the gateware against it beat by beat.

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
CONTROL_FIELDS = ("grey_wr", "grey_wg", "grey_wb", "pos_x", "pos_y", "pos_k", "capture", "box_en",
                  "box_x", "box_y", "box_w", "box_h", "box_thick", "box_colour")
#: The controls re-latched at the first beat of every line of a frame until
#: its capture decision.
LINE_FIELDS = ("pos_x", "pos_y", "pos_k", "capture")
#: The error counters (:data:`rtl.spec.regmap.FRAMING_ERRORS`; the component's
#: ``err_<name>``).
ERROR_NAMES = tuple(FRAMING_ERRORS)
_ERR_MAX = (1 << ERROR_COUNTER_WIDTH) - 1


def default_controls(params=None, **kw):
    """A full control set: the register file's reset grey weights (those of
    ``params``, default :class:`FixedParams`), box off, the rest 0."""
    wr, wg, wb = (params or FixedParams()).grey_weights
    c = dict(grey_wr=wr, grey_wg=wg, grey_wb=wb, pos_x=0, pos_y=0, pos_k=0, capture=0, box_en=0,
             box_x=0, box_y=0, box_w=0, box_h=0, box_thick=0, box_colour=0)
    unknown = sorted(set(kw) - set(c))
    if unknown:
        raise ValueError(f"unknown control(s) {unknown}; known: {list(c)}")
    c.update(kw)
    return c


def window_top(pos_y, win_h, k=0):
    """First in-frame row of the big window centred on row ``pos_y`` at step
    ``2**k``: the line at which a frame's capture is decided. The window's
    rows are the cell rows ``[(pos_y >> k) - win_h, (pos_y >> k) + win_h)``,
    so this is always the first line of a cell row."""
    return max(((pos_y >> k) - win_h) << k, 0)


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
    max_width, max_height, win_w, win_h, grey_bits, decim_max : int
        As :class:`rtl.stream.frontend.VideoFrontEnd`.

    Attributes
    ----------
    pixels : list of tuple
        Big-window stream: ``(grey, col, row, in_win, first, last)`` per
        pixel (per cell at ``k > 0``: ``grey`` is the cell's rounded mean,
        ``col``/``row`` are cell coordinates in the big window).
    pixel_sof : list of int
        Per pixel, the number of the start of frame (from 0) of its frame.
    captures : list of dict
        One per capture begun: ``sof`` (number of its start of frame),
        ``line`` (where it was decided, its first row) and the decided
        ``pos_x``, ``pos_y`` and step ``k`` (``pos_k`` clamped to ``decim_max``).
    decided : bool
        The capture of the current frame is decided (the position is fixed
        until the next start of frame).
    pending : bool
        Whether the capture ended with the last line sent is not decided
        yet (a frame of unknown height). When that line completed a cell row,
        its last pixel is held back (the gateware holds it until it knows);
        otherwise the row's partial cells are sent if the frame ends there.
    aborts, dones : int
        ``big_abort`` and ``big_done`` pulses so far (a ``done`` counts when
        the last pixel is emitted).
    abort_at : list of int
        Per ``big_abort``, the number of pixels sent before it (the pulse
        comes after they have all left, before any later one).
    partial_cells, flushes : int
        Cells sent with fewer than ``4**k`` pixels (at the frame's right or
        bottom edge), and partial cell rows sent at the end of a frame of
        unknown height: what a test has exercised.
    errors : dict
        The four saturating counters.
    frame_count, frame_w, frame_h, sofs, eofs : int
    in_sync : bool
    """

    def __init__(self, max_width=BUILD_MAX_WIDTH, max_height=BUILD_MAX_HEIGHT, win_w=64, win_h=64,
                 grey_bits=FixedParams.grey_bits, decim_max=FixedParams.decim_max):
        self.grey_bits = check_grey_bits(grey_bits)
        if not isinstance(decim_max, int) or isinstance(decim_max, bool):
            raise TypeError(f"decim_max={decim_max!r} must be an int")
        FixedParams(decim_max=decim_max)     # the spec's range check
        self.decim_max = decim_max
        self.max_wb = max_width // PPC
        self.max_height = max_height
        self.win_w, self.win_h = win_w, win_h
        self.pixels = []
        self.pixel_sof = []     # per pixel: index of the start of frame of its capture
        self.captures = []
        self.aborts = 0
        self.abort_at = []
        self.dones = 0
        self.partial_cells = self.flushes = 0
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
        self._flush = None      # (k, cells) of a line that may end the capture
        self._hsum = {}         # cell column -> (sum, pixels) so far on this line
        self._cols = {}         # cell column -> (sum, pixels) so far in this cell row
        self._line_cells = []   # (u, col, row, in_win) pushed on this line
        self._cap_sof = 0
        self.errors = {k: 0 for k in ERROR_NAMES}
        self.frame_count = self.frame_w = self.frame_h = 0

    def clear_errors(self):
        self.errors = {k: 0 for k in ERROR_NAMES}

    def step(self):
        """The latched log2 step: ``pos_k``, at most ``decim_max``."""
        return min(self.ctl["pos_k"], self.decim_max)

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
        # one eof pulse a beat, even when a 1-line frame of 1-beat lines
        # completes in the same beat as the frame before it
        self._eof = False
        if tuser:
            if controls is None:
                raise ValueError("a start of frame needs the control values to latch")
            missing = [k for k in CONTROL_FIELDS if k not in controls]
            if missing:
                raise ValueError(f"controls lack {missing}")
        ev = self._framing(tuser, tlast)
        xb, y = ev["xb"], ev["y"]
        if tuser:
            self.ctl = {k: int(controls[k]) for k in CONTROL_FIELDS}
        self.eofs += self._eof
        start = self._decide(tuser, ev["in_frame"], xb, y, controls)
        self._capture(data, tuser, tlast, xb, y, ev, start)
        return self._box(data, ev["in_frame"], xb, y)

    def _framing(self, tuser, tlast):
        """The frame tracker: counters, errors, sync. Returns the beat's
        events and its position ``xb``, ``y`` in the frame."""
        ev = dict(abort=False, close=False, in_frame=False, frame_end=False, last_line=False)
        if tuser:
            self.sofs += 1
            if self.in_sync:
                at_end = self.y == (self.h_exp if self.h_known else self.max_height)
                if self.xb == 0 and self.y >= 1 and (at_end or not self.h_known):
                    ev["close"] = True
                    if not self.h_known:
                        self._complete(self.wb, self.y)
                        self.h_exp, self.h_known = self.y, True
                else:
                    self._err("mid_sof")
                    ev["abort"] = True
                    self.h_known = False
            self.in_sync = True
            self.xb, self.y, self.wb = 0, 0, None
        elif self.in_sync and self.y == (self.h_exp if self.h_known else self.max_height):
            self._err("missing_sof")
            ev["abort"] = True
            self.in_sync = self.h_known = False
        xb, y = ev["xb"], ev["y"] = self.xb, self.y
        if not self.in_sync:
            return ev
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
            ev["abort"] = True
            self.in_sync = self.h_known = False
            return ev
        ev["in_frame"] = True
        ev["last_line"] = self.h_known and y == self.h_exp - 1
        if tlast:
            if y == 0:
                self.wb = xb + 1
            self.xb, self.y = 0, y + 1
            if self.h_known and self.y == self.h_exp:
                ev["frame_end"] = True
                self._complete(self.wb, self.y)
        else:
            self.xb = xb + 1
        return ev

    def _decide(self, tuser, in_frame, xb, y, controls):
        """Late latching of the position and the capture decision; True
        when the capture starts on this beat."""
        if tuser:
            self.decided = False
        if not (in_frame and xb == 0 and not self.decided):
            return False
        if not tuser and controls is not None:
            missing = [k for k in LINE_FIELDS if k not in controls]
            if missing:
                raise ValueError(f"controls lack {missing}")
            self.ctl.update({k: int(controls[k]) for k in LINE_FIELDS})
        k = self.step()
        top = window_top(self.ctl["pos_y"], self.win_h, k)
        start = y == top and bool(self.ctl["capture"])
        self.decided = y >= top
        if start:
            self.captures.append(dict(sof=self.sofs - 1, line=y, pos_x=self.ctl["pos_x"],
                                      pos_y=self.ctl["pos_y"], k=k))
        return start

    def _capture(self, data, tuser, tlast, xb, y, ev, start):
        """The big-window capture: framing of the stream, then the cells of this beat."""
        kill = ev["abort"] and self.live
        if ev["close"] and self.pending:
            self._end_pending()
        if kill:
            self.aborts += 1
            self.abort_at.append(len(self.pixels))
            self.pending = False     # the held pixel leaves without last
            self._flush = None
        if tuser or ev["abort"]:
            self.live = False
        if start:
            self.live, self.started = True, False
            self._cap_sof = self.sofs - 1
        if ev["in_frame"] and xb == 0:
            self._line_cells = []
        if ev["in_frame"] and self.live:
            self._cells(data, tlast, xb, y, ev["last_line"])
        if ev["frame_end"]:
            self.live = False

    def _emit(self, cell, k, col, row, in_win, last):
        total, n = cell
        self.partial_cells += n < 1 << 2 * k
        grey = (total + ((1 << 2 * k) >> 1)) >> (2 * k)
        self.pixels.append((grey, col, row, bool(in_win), not self.started, bool(last)))
        self.pixel_sof.append(self._cap_sof)
        self.dones += bool(last)
        self.started = True

    def _end_pending(self):
        """The frame ended after the capture's last line sent: that line's
        last pixel is the capture's last, or (inside a cell row) its
        partial cells are sent now."""
        if self._flush is None:
            self.pixels[-1] = self.pixels[-1][:5] + (True,)
            self.dones += 1
        else:
            k, cells = self._flush
            for n, (u, col, row, in_win) in enumerate(cells):
                self._emit(self._cols[u], k, col, row, in_win, n == len(cells) - 1)
            self.flushes += 1
        self.pending = False
        self._flush = None

    def _cells(self, data, tlast, xb, y, last_line):
        """Cells of one beat of a live capture: horizontal sums, and when a
        cell ends here (or the line does) its column sum, sent on the last
        line of its cell row or on the capture's last line."""
        c, w, h = self.ctl, self.win_w, self.win_h
        k = self.step()
        s = 1 << k
        cu, cv, v = c["pos_x"] >> k, c["pos_y"] >> k, y >> k
        if not cv - h <= v < cv + h:
            return
        xs = [PPC * xb + p for p in range(PPC)]
        sel = [cu - w <= x >> k < cu + w for x in xs]
        if not any(sel):
            return
        pix = [unpack_pixel((data >> (24 * p)) & 0xFFFFFF) for p in range(PPC)]
        weights = (c["grey_wr"], c["grey_wg"], c["grey_wb"])
        grey = grey_model(np.array(pix, dtype=np.uint8), weights, self.grey_bits)
        done = []
        for p, x in enumerate(xs):
            if not sel[p]:
                continue
            u = x >> k
            if x % s == 0:
                self._hsum[u] = (0, 0)
            hs, n = self._hsum.get(u, (0, 0))
            self._hsum[u] = (hs + int(grey[p]), n + 1)
            if (x + 1) % s == 0 or (tlast and p == PPC - 1):
                done.append(u)
        if not done:
            return               # inside a cell: nothing pushed
        eol = tlast or (xs[-1] + 1) >> k >= cu + w
        bottom = y == ((cv + h) << k) - 1 or last_line
        emit = y % s == s - 1 or bottom
        final = eol and bottom
        maybe = eol and not bottom and not self.h_known
        ywin = cv - h // 2 <= v < cv + h // 2
        for u in done:
            hs, n = self._hsum.pop(u)
            if y % s:
                hs, n = hs + self._cols[u][0], n + self._cols[u][1]
            self._cols[u] = cell = (hs, n)
            col, row = (u - (cu - w)) % (2 * w), (v - (cv - h)) % (2 * h)
            in_win = ywin and cu - w // 2 <= u < cu + w // 2
            self._line_cells.append((u, col, row, in_win))
            if emit:
                self._emit(cell, k, col, row, in_win, final and u == done[-1])
        self.pending = maybe
        self._flush = (k, list(self._line_cells)) if maybe and not emit else None
        if final:
            self.live = False

    def _box(self, data, in_frame, xb, y):
        """The pass-through with the box."""
        c = self.ctl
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
        for p in range(PPC):
            x = PPC * xb + p
            if yo and x0 <= x < x1 and not (yi and x0 + t <= x < x1 - t):
                out = (out & ~(0xFFFFFF << (24 * p))) | (word << (24 * p))
        return out

    def delivered(self):
        """The pixels the gateware has delivered once it has drained: all but
        a last pixel whose ``last`` is still undecided."""
        return self.pixels[:-1] if self.pending and self._flush is None else list(self.pixels)
