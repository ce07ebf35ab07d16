# SPDX-License-Identifier: BSD-2-Clause
"""Lane selection of the big and the tracking window for one video beat.

A beat carries ``lanes`` pixels ``x = lanes*xb + p`` of line ``y``. At the
sampling step ``s = 2**k`` (``docs/stream.md``, "Sampling step") the frame is
cut into aligned cells of ``s x s`` pixels; pixel ``x`` is in cell column
``u = x >> k``, and the window centre ``(pos_x, pos_y)`` in cell
``(cu, cv) = (pos_x >> k, pos_y >> k)``. The big window is the ``2W x 2H``
cells at origin ``(cu - W, cv - H)``, the tracking window the ``W x H``
cells at ``(cu - W/2, cv - H/2)`` (the convention of
:mod:`rtl.stream.window_model`, in cells); at ``k = 0`` cells are pixels.
These are the xInBigRange/yInBigRange and xInRange/yInRange tests of the
paper, done for every lane at once. Purely combinational: the caller
registers the outputs.

Every comparison is on the signed difference ``u - cu`` against constants
(``(x >> k) - (pos_x >> k)``: the shifts are exact floors), so a window
partly (or wholly) outside the frame needs no special case: only
coordinates that exist in the stream are ever tested. Windows are whole
cells, so every lane of a cell gets the same flags.
"""

from amaranth import Cat, Module, Signal, signed
from amaranth.lib import wiring
from amaranth.lib.wiring import In, Out

from ..spec.params import X_WIDTH, Y_WIDTH, FixedParams, check_window, ilog2, is_pow2
from .widthconv import check_decim_max, k_shape

__all__ = ["WindowSelect"]


class WindowSelect(wiring.Component):
    """Which lanes of a beat are in the big and in the tracking window.

    Parameters
    ----------
    win_w, win_h : int
        Tracking window in cells, powers of two from 8 to 1024.
    xb_width, y_width : int
        Widths of the beat index and of the line number.
    pos_x_width, pos_y_width : int
        Widths of the window centre.
    lanes : int
        Pixels per beat, a power of two.
    decim_max : int
        Largest ``pos_k`` (``FixedParams.decim_max``, 0..6).

    Attributes
    ----------
    pos_x, pos_y : In
        Window centre (full-resolution frame coordinates).
    pos_k : In(range(decim_max + 1))
        log2 of the step.
    xb, y : In
        Beat index in the line and line number of the beat.
    big : Out(lanes)
        Lane ``p`` is inside the big window (its line too).
    win : Out(lanes)
        Lane ``p`` is inside the tracking window (its line too).
    col : Out(range(2 * win_w))
        Big-window cell column of lane 0, modulo ``2 * win_w``: lane ``p``
        is at ``col + (p >> k)`` when ``2**k <= lanes``, exact for every
        selected lane.
    row : Out(range(2 * win_h))
        Big-window cell row of the line (meaningful when the line is inside).
    row_last : Out(1)
        The line is the last (bottom) line of the big window.
    right_edge : Out(1)
        No lane of the next beat is inside the big window's columns: a
        selected lane of this beat is the rightmost of its line.
    cell_start, cell_end : Out(1)
        Lane 0 is the first pixel of its cell / the last lane is the last
        pixel of its cell (both always at ``2**k <= lanes``).
    sub_first, sub_last : Out(1)
        The line is the first / the last line of its cell row (both always
        at ``k = 0``).
    """

    def __init__(self, win_w=64, win_h=64, *, xb_width=10, y_width=Y_WIDTH, pos_x_width=X_WIDTH,
                 pos_y_width=Y_WIDTH, lanes=4, decim_max=FixedParams.decim_max):
        check_window("win_w", win_w)
        check_window("win_h", win_h)
        for name, v in (("xb_width", xb_width), ("y_width", y_width),
                        ("pos_x_width", pos_x_width), ("pos_y_width", pos_y_width)):
            if not isinstance(v, int) or isinstance(v, bool) or not 1 <= v <= 16:
                raise ValueError(f"{name}={v!r} must be an int in 1..16")
        if not is_pow2(lanes) or lanes > 8:
            raise ValueError(f"lanes={lanes!r} must be a power of two up to 8")
        self._w, self._h, self._lanes = win_w, win_h, lanes
        self._dmax = check_decim_max(decim_max)
        super().__init__({
            "pos_x": In(pos_x_width), "pos_y": In(pos_y_width),
            "pos_k": In(k_shape(decim_max)),
            "xb": In(xb_width), "y": In(y_width),
            "big": Out(lanes), "win": Out(lanes),
            "col": Out(range(2 * win_w)), "row": Out(range(2 * win_h)),
            "row_last": Out(1), "right_edge": Out(1),
            "cell_start": Out(1), "cell_end": Out(1),
            "sub_first": Out(1), "sub_last": Out(1),
        })

    def elaborate(self, platform):
        m = Module()
        w, h, n = self._w, self._h, self._lanes
        k = self.pos_k
        xw = len(self.xb) + ilog2(n) + 1        # room for the next beat's first pixel
        dwx = max(xw, len(self.pos_x)) + 1      # a difference of two unsigned values
        dwy = max(len(self.y), len(self.pos_y)) + 1
        y1 = Signal(len(self.y) + 1)
        m.d.comb += y1.eq(self.y + 1)
        dv = Signal(signed(dwy))
        m.d.comb += dv.eq((self.y >> k) - (self.pos_y >> k))
        y_big = (dv >= -h) & (dv < h)
        y_win = (dv >= -(h // 2)) & (dv < h // 2)
        big, win, dus = [], [], []
        cu = self.pos_x >> k
        for p in range(n + 1):
            # lane p of this beat; p = n is the first pixel of the next beat
            x = Signal(xw, name=f"x{p}")
            m.d.comb += x.eq((self.xb << ilog2(n)) + p)
            du = Signal(signed(dwx), name=f"du{p}")
            m.d.comb += du.eq((x >> k) - cu)
            dus.append((x, du))
        for x, du in dus[:n]:
            big.append(y_big & (du >= -w) & (du < w))
            win.append(y_win & (du >= -(w // 2)) & (du < w // 2))
        x0, du0 = dus[0]
        xn, dun = dus[n]
        m.d.comb += [
            self.big.eq(Cat(*big)),
            self.win.eq(Cat(*win)),
            self.col.eq((du0 + w)[:ilog2(2 * w)]),
            self.row.eq((dv + h)[:ilog2(2 * h)]),
            # multiples of 2**k: the shifts drop nothing
            self.cell_start.eq(((x0 >> k) << k) == x0),
            self.cell_end.eq(((xn >> k) << k) == xn),
            self.sub_first.eq(((self.y >> k) << k) == self.y),
            self.sub_last.eq(((y1 >> k) << k) == y1),
            self.row_last.eq((dv == h - 1) & self.sub_last),
            self.right_edge.eq(dun >= w),
        ]
        return m
