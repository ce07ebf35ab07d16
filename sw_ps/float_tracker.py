# SPDX-License-Identifier: BSD-2-Clause
"""float64 MOSSE reference tracker (Bolme et al.; seed paper section III).

Same structure and conventions as the bit-exact model (``sim/model.py``) but
in float64 throughout: grey, log, zero mean and unit variance, 2-D
Hanning window; initialisation per eq. 4 (``sw_ps/init.py``); tracking by the
correlation peak of a search window at the previous position, with the peak
index wrapped to a signed displacement; update per eqs. 5-7 with the window
re-cut at the new position. The window is cut with edge replication, so a box
at or beyond the frame border never fails.

The grey is the one thing not in float64 by default: ``grey="fixed"`` takes
the fixed model's integer grey (``rtl.stream.grey_model.grey_model`` at
``params.grey_bits``, with ``params.grey_weights``), in 8-bit units, so the
reference differs from the bit-exact model by the arithmetic after the grey
only; ``grey="exact"`` takes the same weighted sum unrounded
(``grey_exact``), which shows what the grey's rounding costs.
"""

import numpy as np

from rtl.spec.params import FixedParams
from rtl.stream.grey_model import check_weights, grey_exact, grey_model, grey_units
from rtl.position_model import fit_decim
from rtl.stream.decim_model import cell_pixel_index, check_decim
from rtl.stream.window_model import clamp_position, extract_window
from sw_ps.frames import box_at, box_centre, check_box, check_frame
from .float_ref import (fft_scaled, filter_from_ab, gauss_spectrum, preprocess_float,
                        psr_float, response_float)
from rtl.spec.regmap import COAST_RATE_RESET, COAST_RATE_WIDTH
from .init import InitConfig, box_sampling_step, init_from_grey

__all__ = ["FloatTracker", "FloatStep", "GREY_MODES"]

#: The grey a :class:`FloatTracker` works on: the fixed model's rounded
#: integer grey, or the same weighted sum unrounded.
GREY_MODES = ("fixed", "exact")


class FloatStep:
    __slots__ = ("cx", "cy", "dx", "dy", "k", "coasting", "peak", "psr", "updated", "response")

    def __init__(self, **kw):
        for k, v in kw.items():
            setattr(self, k, v)


class FloatTracker:
    """The float64 reference.

    Parameters
    ----------
    params : FixedParams
        Only the structural fields are used (window, sigma, reg, eta), and
        ``grey_bits`` and ``grey_weights`` for the grey.
    psr_threshold : float
        Update gate (0 disables it).
    init_config : InitConfig
    grey : str
        One of :data:`GREY_MODES`: ``"fixed"`` (default), the bit-exact
        model's ``grey_bits``-bit grey in 8-bit units; ``"exact"``,
        ``(wr*R + wg*G + wb*B) / 256`` unrounded.
    grey_weights : tuple or None
        The weights; default ``params.grey_weights``.
    """

    name = "mosse4k-float"

    def __init__(self, params=None, *, psr_threshold=0.0, init_config=None, track=True,
                 update=True, grey="fixed", grey_weights=None, coast_threshold=0.0,
                 coast_rate=COAST_RATE_RESET, adaptive=True):
        self.params = params or FixedParams()
        if not isinstance(self.params, FixedParams):
            raise TypeError(f"params must be FixedParams, got {type(self.params).__name__}")
        if not isinstance(psr_threshold, (int, float)) or psr_threshold < 0:
            raise ValueError(f"psr_threshold={psr_threshold!r} must be a number >= 0")
        if grey not in GREY_MODES:
            raise ValueError(f"grey={grey!r} must be one of {GREY_MODES}")
        self.grey = grey
        self.grey_weights = check_weights(grey_weights or self.params.grey_weights)
        self.psr_threshold = float(psr_threshold)
        if not isinstance(coast_threshold, (int, float)) or coast_threshold < 0:
            raise ValueError(f"coast_threshold={coast_threshold!r} must be a number >= 0")
        self.coast_threshold = float(coast_threshold)
        self.coast_rate = coast_rate / (1 << COAST_RATE_WIDTH)
        self.adaptive = bool(adaptive)
        self.velocity = (0.0, 0.0)
        self.init_config = init_config or InitConfig()
        self.track = bool(track)
        self.do_update = bool(update)
        self.eta = 2.0 ** -self.params.eta_shift
        self._g = gauss_spectrum(self.params)
        self.pos = None
        self.decim = 0
        self.last = None

    def _grey(self, rgb):
        """float64 grey in 8-bit units."""
        if self.grey == "exact":
            return grey_exact(rgb, self.grey_weights)
        gb = self.params.grey_bits
        return grey_units(grey_model(rgb, self.grey_weights, gb), gb)

    def _grey_window(self, frame, cx, cy, w, h):
        """float64 grey of a window of cells of ``2**decim`` pixels: the
        exact cell means (edge replication), where the fixed model rounds
        them (``rtl/stream/decim_model.py``)."""
        k = self.decim
        if k == 0:
            return self._grey(extract_window(frame, cx, cy, w, h))
        s = 1 << k
        fy, fx = cell_pixel_index(cx, cy, k, w, h, frame.shape[1], frame.shape[0])
        g = self._grey(frame[fy][:, fx])
        return g.reshape(h, s, w, s).mean(axis=(1, 3))

    def _new_coordinate(self, c, d, r_prev, r_peak, r_next):
        """The fixed model's position rule (``rtl/position_model.py``) with
        the parabola's vertex in float64."""
        k = self.decim
        den = 2.0 * (2.0 * r_peak - r_prev - r_next)
        sub = (r_next - r_prev) / den if den > 0 else 0.0
        mid = ((1 << k) - 1) / 2
        return ((int(c) >> k) << k) + int(np.floor((d + sub) * (1 << k) + mid + 0.5))

    def init(self, frame, box, decim=None):
        check_frame(frame)
        check_box(box, frame.shape)
        p = self.params
        fh, fw = frame.shape[:2]
        cx, cy = clamp_position(*box_centre(box), fw, fh)
        self.pos = (cx, cy)
        self.size = (float(box[2]), float(box[3]))
        self.velocity = (0.0, 0.0)
        if decim is None:
            decim = box_sampling_step(box, p) if self.adaptive else 0
        self.decim = fit_decim(check_decim(decim, p.decim_max), fw, fh)
        # the patch in the grey of every other window: with "fixed" the one
        # the PL would hand to the PS
        patch = self._grey_window(frame, cx, cy, p.patch_w, p.patch_h)
        self.a, self.b = init_from_grey(patch, p, self.init_config)
        self.hc = filter_from_ab(self.a, self.b, p)
        return self

    def _spectrum(self, frame, cx, cy):
        p = self.params
        return fft_scaled(preprocess_float(self._grey_window(frame, cx, cy, p.win_w, p.win_h), p), p)

    def step(self, frame):
        if self.pos is None:
            raise RuntimeError("init() must be called before step()")
        check_frame(frame)
        p = self.params
        fh, fw = frame.shape[:2]
        cx, cy = self.pos
        r = response_float(self._spectrum(frame, cx, cy), self.hc, p)
        py, px, peak, psr = psr_float(r, p)
        dx = px if px < p.win_w // 2 else px - p.win_w
        dy = py if py < p.win_h // 2 else py - p.win_h
        h, w = r.shape
        coasting = self.coast_threshold != 0 and psr < self.coast_threshold
        x0, y0 = cx, cy
        if self.track and coasting:
            vx, vy = self.velocity
            cx, cy = clamp_position(cx + int(np.floor(vx + 0.5)), cy + int(np.floor(vy + 0.5)),
                                    fw, fh)
        elif self.track:
            cx, cy = clamp_position(
                self._new_coordinate(cx, dx, r[py, (px - 1) % w], r[py, px], r[py, (px + 1) % w]),
                self._new_coordinate(cy, dy, r[(py - 1) % h, px], r[py, px], r[(py + 1) % h, px]),
                fw, fh)
            self.velocity = tuple(v + self.coast_rate * (c1 - c0 - v)
                                  for v, c0, c1 in zip(self.velocity, (x0, y0), (cx, cy)))
        updated = False
        if self.do_update and not coasting and (self.psr_threshold == 0
                                                or psr >= self.psr_threshold):
            f = self._spectrum(frame, cx, cy)
            self.a = (1 - self.eta) * self.a + self.eta * self._g * np.conj(f)
            self.b = (1 - self.eta) * self.b + self.eta * np.real(f * np.conj(f))
            self.hc = filter_from_ab(self.a, self.b, p)
            updated = True
        self.pos = (cx, cy)
        self.last = FloatStep(cx=cx, cy=cy, dx=dx, dy=dy, k=self.decim, peak=peak, psr=psr,
                              updated=updated, response=r, coasting=coasting)
        return self.last

    def update(self, frame):
        res = self.step(frame)
        return True, box_at(res.cx, res.cy, self.size)
