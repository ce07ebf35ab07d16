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

``channels=2`` adds a second feature channel, the gradient magnitude
``|gx| + |gy|`` of the same grey window (:func:`sw_ps.float_ref.gradient_magnitude`),
with its own zero mean, unit variance and the same Hanning window; the
filter is the multi-channel MOSSE one: ``A_c = G conj(F_c)`` per channel,
one ``B = sum_c F_c conj(F_c)``, the response ``ifft2(sum_c F_c Hc_c)``.
The filter state is kept per channel, ``(channels, win_h, win_w)``, for
either setting; with one channel the arithmetic is the single-channel one.
"""

import numpy as np

from rtl.spec.params import FixedParams
from rtl.stream.grey_model import check_weights, grey_exact, grey_model, grey_units
from rtl.position_model import fit_decim
from rtl.scale_model import allowed, big_bounds, choose, corners, one
from rtl.stream.decim_model import cell_pixel_index, cell_pixels, check_decim
from rtl.stream.window_model import clamp_position, extract_window
from sw_ps.frames import box_at, box_centre, check_box, check_frame
from .float_ref import (fft_scaled, filter_from_ab, gauss_spectrum,
                        gradient_magnitude, preprocess_float, psr_float, response_channels,
                        standardise_float)
from rtl.spec.regmap import (COAST_RATE_RESET, COAST_RATE_WIDTH, SCALE_LIMIT_RESET,
                              SCALE_STEP_FRAC)
from .init import InitConfig, box_sampling_step, init_from_features

__all__ = ["FloatTracker", "FloatStep", "GREY_MODES", "CHANNELS"]

#: The grey a :class:`FloatTracker` works on: the fixed model's rounded
#: integer grey, or the same weighted sum unrounded.
GREY_MODES = ("fixed", "exact")
#: The feature channels a :class:`FloatTracker` can use: 1, the grey;
#: 2, the grey and its gradient magnitude.
CHANNELS = (1, 2)


class FloatStep:
    __slots__ = ("cx", "cy", "dx", "dy", "k", "coasting", "peak", "psr", "updated", "response",
                 "z", "n", "size", "scale_won")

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
    scale_step, scale_limit, scale_margin
        The scale search as ``SCALE`` sets it in the PL (``step`` in
        ``1/2**SCALE_STEP_FRAC``; 0 off), with the scale, its candidates and
        the box size in float64 (:mod:`rtl.scale_model` has the rules).
    channels : int
        One of :data:`CHANNELS`: 1 (default), the grey only, the PL's
        tracker; 2, the grey and its gradient magnitude (a float what-if,
        not in the PL).
    """

    name = "mosse4k-float"

    def __init__(self, params=None, *, psr_threshold=0.0, init_config=None, track=True,
                 update=True, grey="fixed", grey_weights=None, coast_threshold=0.0,
                 coast_rate=COAST_RATE_RESET, adaptive=True, scale_step=0,
                 scale_limit=SCALE_LIMIT_RESET, scale_margin=0.0, channels=1):
        self.params = params or FixedParams()
        if not isinstance(self.params, FixedParams):
            raise TypeError(f"params must be FixedParams, got {type(self.params).__name__}")
        if not isinstance(psr_threshold, (int, float)) or psr_threshold < 0:
            raise ValueError(f"psr_threshold={psr_threshold!r} must be a number >= 0")
        if grey not in GREY_MODES:
            raise ValueError(f"grey={grey!r} must be one of {GREY_MODES}")
        if not isinstance(channels, (int, np.integer)) or isinstance(channels, bool):
            raise TypeError(f"channels={channels!r} must be an int, one of {CHANNELS}")
        if channels not in CHANNELS:
            raise ValueError(f"channels={channels!r} must be one of {CHANNELS} "
                             f"(1: grey; 2: grey and gradient magnitude)")
        self.channels = int(channels)
        self.grey = grey
        self.grey_weights = check_weights(grey_weights or self.params.grey_weights)
        self.psr_threshold = float(psr_threshold)
        if not isinstance(coast_threshold, (int, float)) or coast_threshold < 0:
            raise ValueError(f"coast_threshold={coast_threshold!r} must be a number >= 0")
        self.coast_threshold = float(coast_threshold)
        self.coast_rate = coast_rate / (1 << COAST_RATE_WIDTH)
        self.adaptive = bool(adaptive)
        if not isinstance(scale_step, int) or isinstance(scale_step, bool) or scale_step < 0:
            raise ValueError(f"scale_step={scale_step!r} must be an int >= 0")
        self.scale_step = scale_step
        self.scale_factor = scale_step / (1 << SCALE_STEP_FRAC)
        self.scale_limit = int(scale_limit)
        self.scale_margin = float(scale_margin)
        self.z, self.n = 1.0, 0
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

    def _scaled_window(self, frame, cx, cy, z, cap):
        """The window at scale ``z`` (cells a sample): the bilinear mean of
        exact cell means at ``u_i = c + (i - n/2) z``, both cells clamped
        into the frame's cells within the big window captured around
        ``cap`` (the rule of :mod:`rtl.scale_model`, in float64)."""
        p, k = self.params, self.decim
        s = 1 << k
        fcw, fch = frame.shape[1] >> k, frame.shape[0] >> k
        lx, hx, ly, hy = big_bounds(cap[0] >> k, cap[1] >> k, fcw, fch, p)

        def axis(c, n, lo, hi):
            u = (int(c) >> k) + (np.arange(n) - n // 2) * z
            x0 = np.floor(u)
            return (np.clip(x0, lo, hi).astype(int), np.clip(x0 + 1, lo, hi).astype(int),
                    u - x0)
        def cells(ys, xs):
            fy, fx = cell_pixels(ys, xs, k)
            return self._grey(frame[fy][:, fx]).reshape(len(ys), s, len(xs), s).mean(axis=(1, 3))
        xa, xb, fx = axis(cx, p.win_w, lx, hx)
        ya, yb, fy = axis(cy, p.win_h, ly, hy)
        a, b, c, d = corners(cells, xa, xb, ya, yb)
        top = a * (1 - fx) + b * fx
        bot = c * (1 - fx) + d * fx
        return top * (1 - fy[:, None]) + bot * fy[:, None]

    def _new_coordinate(self, c, d, r_prev, r_peak, r_next, z=1.0):
        """The fixed model's position rule (``rtl/position_model.py``,
        :func:`rtl.scale_model.scaled_coordinate`) with the parabola's vertex
        in float64 and the displacement in samples of ``z`` cells."""
        k = self.decim
        den = 2.0 * (2.0 * r_peak - r_prev - r_next)
        sub = (r_next - r_prev) / den if den > 0 else 0.0
        mid = ((1 << k) - 1) / 2
        return ((int(c) >> k) << k) + int(np.floor((d + sub) * z * (1 << k) + mid + 0.5))

    def init(self, frame, box, decim=None):
        check_frame(frame)
        check_box(box, frame.shape)
        p = self.params
        fh, fw = frame.shape[:2]
        cx, cy = clamp_position(*box_centre(box), fw, fh)
        self.pos = (cx, cy)
        self.size = (float(box[2]), float(box[3]))
        self.box_size = self.size
        self.z, self.n = 1.0, 0
        self.velocity = (0.0, 0.0)
        if decim is None:
            decim = box_sampling_step(box, p) if self.adaptive else 0
        self.decim = fit_decim(check_decim(decim, p.decim_max), fw, fh)
        # the patch in the grey of every other window: with "fixed" the one
        # the PL would hand to the PS
        patch = self._grey_window(frame, cx, cy, p.patch_w, p.patch_h)
        # the PS's own augmentation (init_from_grey is its one-channel case),
        # so that with one channel the reference is the PL's tracker
        self.a, self.b = init_from_features(patch, self._features, p, self.init_config)
        self._set_filter()
        return self

    def _features(self, g):
        """The preprocessed channels ``(channels, win_h, win_w)`` of a grey
        window: its log-normalised grey, then (2 channels) its gradient
        magnitude, taken on the grey cells before the log, normalised."""
        p = self.params
        x = [preprocess_float(g, p)]
        if self.channels == 2:
            x.append(standardise_float(gradient_magnitude(g), p))
        return np.stack(x)

    def _set_filter(self):
        """``Hc_c = A_c / (B + reg)``, every channel over the one ``B``."""
        self.hc = np.stack([filter_from_ab(a, self.b, self.params) for a in self.a])

    def _spectrum(self, frame, cx, cy, z=1.0, cap=None):
        p = self.params
        if z == 1.0:
            g = self._grey_window(frame, cx, cy, p.win_w, p.win_h)
        else:
            g = self._scaled_window(frame, cx, cy, z, cap or (cx, cy))
        return fft_scaled(self._features(g), p)

    def _pass(self, frame, cx, cy, z):
        p = self.params
        r = response_channels(self._spectrum(frame, cx, cy, z), self.hc, p)
        return (r, *psr_float(r, p))

    def _scale_passes(self, frame, cx, cy):
        """The passes at ``z`` and (with a scale step) at ``z (1 -/+ step)``
        where allowed; ``(centre pass, winner, its z, direction)``: the
        centre pass moves the position, the winner only chooses the scale."""
        p, k, o = self.params, self.decim, self.z
        passes, zs = [self._pass(frame, cx, cy, o), None, None], [o, None, None]
        if self.scale_step:
            for i, d in ((1, -1), (2, 1)):
                zc = o * (1 + d * self.scale_factor)
                # the PL's range rule, with z in cells (one(p) is one cell)
                if allowed(d, zc * one(p), self.n, k, self.scale_limit, p):
                    passes[i], zs[i] = self._pass(frame, cx, cy, zc), zc
        won = choose([q[4] if q else None for q in passes], self.scale_margin)
        return passes[0], won, zs[won], (0, -1, 1)[won]

    def step(self, frame):
        if self.pos is None:
            raise RuntimeError("init() must be called before step()")
        check_frame(frame)
        p = self.params
        fh, fw = frame.shape[:2]
        cx, cy = self.pos
        (r, py, px, peak, psr), won, zw, dirn = self._scale_passes(frame, cx, cy)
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
                self._new_coordinate(cx, dx, r[py, (px - 1) % w], r[py, px], r[py, (px + 1) % w],
                                     self.z),
                self._new_coordinate(cy, dy, r[(py - 1) % h, px], r[py, px], r[(py + 1) % h, px],
                                     self.z),
                fw, fh)
            self.velocity = tuple(v + self.coast_rate * (c1 - c0 - v)
                                  for v, c0, c1 in zip(self.velocity, (x0, y0), (cx, cy)))
        if coasting or not self.track:
            zw, dirn = self.z, 0
        updated = False
        if self.do_update and not coasting and (self.psr_threshold == 0
                                                or psr >= self.psr_threshold):
            f = self._spectrum(frame, cx, cy, zw, (x0, y0))
            self.a = (1 - self.eta) * self.a + self.eta * self._g * np.conj(f)
            self.b = (1 - self.eta) * self.b + self.eta * np.sum(np.real(f * np.conj(f)), axis=0)
            self._set_filter()
            updated = True
        k = self.decim
        self.n += dirn
        self.size = tuple(v * (1 + dirn * self.scale_factor) for v in self.size)
        if zw > 1.0 and k < p.decim_max:
            zw, self.decim = zw / 2, k + 1
        elif zw < 0.5 and k > 0:
            zw, self.decim = zw * 2, k - 1
        self.z = zw
        self.pos = (cx, cy)
        self.last = FloatStep(cx=cx, cy=cy, dx=dx, dy=dy, k=k, peak=peak, psr=psr,
                              updated=updated, response=r, coasting=coasting, z=self.z,
                              n=self.n, size=self.size, scale_won=won)
        return self.last

    def update(self, frame):
        res = self.step(frame)
        return True, box_at(res.cx, res.cy, self.size)
