# SPDX-License-Identifier: BSD-2-Clause
"""Lane selection of the big and the tracking window for one video beat.

A beat carries ``lanes`` pixels ``x = lanes*xb + p`` of line ``y``. The big
window is ``2W x 2H`` at origin ``(pos_x - W, pos_y - H)``, the tracking window
``W x H`` at ``(pos_x - W/2, pos_y - H/2)`` (the convention of
:mod:`rtl.stream.window_model`). These are the xInBigRange/yInBigRange and
xInRange/yInRange tests of the paper, done for every lane at once. Purely
combinational: the caller registers the outputs.

Every comparison is on the signed difference ``x - pos_x`` against constants,
so a window partly (or wholly) outside the frame needs no special case: only
coordinates that exist in the stream are ever tested.
"""

from amaranth import Cat, Module, Signal, signed
from amaranth.lib import wiring
from amaranth.lib.wiring import In, Out

from ..spec.params import X_WIDTH, Y_WIDTH, check_window, ilog2, is_pow2

__all__ = ["WindowSelect"]


class WindowSelect(wiring.Component):
    """Which lanes of a beat are in the big and in the tracking window.

    Parameters
    ----------
    win_w, win_h : int
        Tracking window, powers of two from 8 to 1024.
    xb_width, y_width : int
        Widths of the beat index and of the line number.
    pos_x_width, pos_y_width : int
        Widths of the window centre.
    lanes : int
        Pixels per beat, a power of two.

    Attributes
    ----------
    pos_x, pos_y : In
        Window centre (frame coordinates).
    xb, y : In
        Beat index in the line and line number of the beat.
    big : Out(lanes)
        Lane ``p`` is inside the big window (its line too).
    win : Out(lanes)
        Lane ``p`` is inside the tracking window (its line too).
    col : Out(range(2 * win_w))
        Big-window column of lane 0, modulo ``2 * win_w``: lane ``p`` is at
        ``col + p`` (mod ``2 * win_w``), exact for every selected lane.
    row : Out(range(2 * win_h))
        Big-window row of the line (meaningful when the line is inside).
    row_last : Out(1)
        The line is the bottom row of the big window.
    right_edge : Out(1)
        No lane of the next beat is inside the big window's columns: a
        selected lane of this beat is the rightmost of its line.
    """

    def __init__(self, win_w=64, win_h=64, *, xb_width=10, y_width=Y_WIDTH, pos_x_width=X_WIDTH,
                 pos_y_width=Y_WIDTH, lanes=4):
        check_window("win_w", win_w)
        check_window("win_h", win_h)
        for name, v in (("xb_width", xb_width), ("y_width", y_width),
                        ("pos_x_width", pos_x_width), ("pos_y_width", pos_y_width)):
            if not isinstance(v, int) or isinstance(v, bool) or not 1 <= v <= 16:
                raise ValueError(f"{name}={v!r} must be an int in 1..16")
        if not is_pow2(lanes) or lanes > 8:
            raise ValueError(f"lanes={lanes!r} must be a power of two up to 8")
        self._w, self._h, self._lanes = win_w, win_h, lanes
        super().__init__({
            "pos_x": In(pos_x_width), "pos_y": In(pos_y_width),
            "xb": In(xb_width), "y": In(y_width),
            "big": Out(lanes), "win": Out(lanes),
            "col": Out(range(2 * win_w)), "row": Out(range(2 * win_h)),
            "row_last": Out(1), "right_edge": Out(1),
        })

    def elaborate(self, platform):
        m = Module()
        w, h, n = self._w, self._h, self._lanes
        xw = len(self.xb) + ilog2(n)
        dwx = max(xw, len(self.pos_x)) + 1     # a difference of two unsigned values
        dwy = max(len(self.y), len(self.pos_y)) + 1
        dy = Signal(signed(dwy))
        m.d.comb += dy.eq(self.y - self.pos_y)
        y_big = (dy >= -h) & (dy < h)
        y_win = (dy >= -(h // 2)) & (dy < h // 2)
        big, win, dxs = [], [], []
        for p in range(n):
            dx = Signal(signed(dwx), name=f"dx{p}")
            m.d.comb += dx.eq(((self.xb << ilog2(n)) + p) - self.pos_x)
            dxs.append(dx)
            big.append(y_big & (dx >= -w) & (dx < w))
            win.append(y_win & (dx >= -(w // 2)) & (dx < w // 2))
        m.d.comb += [
            self.big.eq(Cat(*big)),
            self.win.eq(Cat(*win)),
            self.col.eq((dxs[0] + w)[:ilog2(2 * w)]),
            self.row.eq((dy + h)[:ilog2(2 * h)]),
            self.row_last.eq(dy == h - 1),
            self.right_edge.eq(dxs[-1] >= w - 1),
        ]
        return m
