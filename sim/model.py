"""Bit-exact model of the PL tracker: one frame step, composed of the
per-component models in ``rtl/`` (each the single source of truth of its
function).

Per frame, with ``(cx, cy)`` the position the front end took for the frame
(the tracker's last result, taken up to the line where the big window begins):

1. grey of the window at ``(cx, cy)`` (clamped coordinates, ``rtl/stream``);
2. preprocessing, 2-D FFT, ``P = F * Hc``, 2-D IFFT;
3. peak (first maximum in raster order), wrapped displacement, PSR;
4. with ``track``: new position ``clamp((cx, cy) + d)`` to the frame;
5. with ``update`` and ``psr >= psr_threshold`` (a threshold of 0 always
   passes): the window at the new position is preprocessed and transformed,
   A and B are updated by shifts and ``Hc = A / (B + reg)`` is recomputed.
"""

from dataclasses import dataclass, field

import numpy as np

from rtl.cmul_model import cmul_model
from rtl.fft.model import fft2d
from rtl.spec.gauss import gauss_table
from rtl.spec.params import FixedParams
from rtl.peak_model import displacement, peak_model, psr_model
from rtl.preproc_model import hann_table, log_lut, preprocess
from rtl.stream.grey_model import check_weights, grey_model
from rtl.stream.window_model import clamp_position, extract_window
from rtl.update_model import divide_model, update_model
from sw_ps.init import InitConfig, init_filter, quantise_ab
from sw_ps.frames import box_at, box_centre, check_box, check_frame

__all__ = ["FixedTracker", "StepResult", "Flags"]


@dataclass
class Flags:
    """Sticky error and overflow flags (the status register's bits)."""
    fft_overflow: bool = False
    cmul_overflow: bool = False
    coef_saturated: bool = False
    div_by_zero: bool = False
    pre_overflow: bool = False

    def as_dict(self):
        return dict(self.__dict__)


@dataclass
class StepResult:
    cx: int
    cy: int
    dx: int
    dy: int
    peak: int
    psr: int
    updated: bool
    response: np.ndarray = field(repr=False, default=None)

    @property
    def psr_float(self):
        return self.psr / 65536.0


class FixedTracker:
    """The hardware's tracker, bit for bit.

    Parameters
    ----------
    params : FixedParams
    psr_threshold : float
        Update gate (0 disables it).
    init_config : InitConfig
        The PS initialisation's perturbations.
    grey_weights : tuple or None
        The grey register; defaults to ``params.grey_weights``.
    track, update : bool
        The control flags.
    """

    name = "mosse4k-hw"

    def __init__(self, params=None, *, psr_threshold=0.0, init_config=None,
                 grey_weights=None, track=True, update=True):
        self.params = params or FixedParams()
        if not isinstance(self.params, FixedParams):
            raise TypeError(f"params must be FixedParams, got {type(self.params).__name__}")
        if not isinstance(psr_threshold, (int, float)) or psr_threshold < 0:
            raise ValueError(f"psr_threshold={psr_threshold!r} must be a number >= 0")
        p = self.params
        self.psr_threshold_q = min(int(round(psr_threshold * (1 << p.psr_frac))),
                                   (1 << p.psr_width) - 1)
        self.init_config = init_config or InitConfig()
        self.grey_weights = check_weights(grey_weights or p.grey_weights)
        self.track = bool(track)
        self.do_update = bool(update)
        self._lut = log_lut(p)
        self._hann = hann_table(p)
        self._g = gauss_table(p, half=True)
        self.flags = Flags()
        self.pos = None
        self.size = None
        self.frame_size = None
        self.last = None

    # -- initialisation (PS side, then the PL derives Hc) --------------------

    def patch(self, frame, cx, cy):
        """The grey patch the PL hands to the PS."""
        p = self.params
        rgb = extract_window(frame, cx, cy, p.patch_w, p.patch_h)
        return grey_model(rgb, self.grey_weights)

    def load_coefficients(self, a_re, a_im, b):
        """Take A and B as written by the PS; derive Hc."""
        shape = (self.params.win_h, self.params.half_w)
        for name, arr in (("a_re", a_re), ("a_im", a_im), ("b", b)):
            if np.shape(arr) != shape:
                raise ValueError(f"{name} shape {np.shape(arr)} is not {shape}")
        self.a_re = np.array(a_re, dtype=object)
        self.a_im = np.array(a_im, dtype=object)
        self.b = np.array(b, dtype=object)
        self.h_re, self.h_im, div0 = divide_model(self.a_re, self.a_im, self.b, self.params)
        self.flags.div_by_zero |= div0

    def init(self, frame, box):
        """Initialise on ``box = (x, y, w, h)`` in ``frame``."""
        check_frame(frame)
        check_box(box, frame.shape)
        fh, fw = frame.shape[:2]
        self.frame_size = (fw, fh)
        cx, cy = clamp_position(*box_centre(box), fw, fh)
        self.pos = (cx, cy)
        self.size = (float(box[2]), float(box[3]))
        patch = self.patch(frame, cx, cy)
        a, b = init_filter(patch, self.params, self.init_config)
        ar, ai, bq, sat = quantise_ab(a, b, self.params)
        self.flags.coef_saturated |= sat
        self.load_coefficients(ar, ai, bq)
        return self

    # -- one frame -------------------------------------------------------------

    def _window(self, frame, cx, cy):
        p = self.params
        rgb = extract_window(frame, cx, cy, p.win_w, p.win_h)
        return grey_model(rgb, self.grey_weights)

    def _spectrum(self, frame, cx, cy):
        x, st = preprocess(self._window(frame, cx, cy), self.params, self._lut, self._hann)
        self.flags.pre_overflow |= st["overflow"]
        fr, fi, over = fft2d(x, np.zeros_like(x), self.params)
        self.flags.fft_overflow |= over
        return fr, fi

    def response(self, frame, cx, cy):
        """Correlation response (int64, real part of the IFFT) at a position."""
        fr, fi = self._spectrum(frame, cx, cy)
        pr, pi, over = cmul_model(fr, fi, self.h_re, self.h_im, self.params)
        self.flags.cmul_overflow |= over
        rr, _, over = fft2d(pr, pi, self.params, inverse=True)
        self.flags.fft_overflow |= over
        return rr

    def step(self, frame):
        """Process one frame; returns a :class:`StepResult`."""
        if self.pos is None:
            raise RuntimeError("init() must be called before step()")
        check_frame(frame)
        p = self.params
        fh, fw = frame.shape[:2]
        cx, cy = self.pos
        r = self.response(frame, cx, cy)
        py, px, peak = peak_model(r)
        psr, _ = psr_model(r, py, px, p)
        dx, dy = displacement(px, py, p)
        if self.track:
            cx, cy = clamp_position(cx + dx, cy + dy, fw, fh)
        updated = False
        if self.do_update and psr >= self.psr_threshold_q:
            fr, fi = self._spectrum(frame, cx, cy)
            hw = p.half_w
            self.a_re, self.a_im, self.b, sat = update_model(
                self.a_re, self.a_im, self.b, fr[:, :hw], fi[:, :hw], self._g, p)
            self.flags.coef_saturated |= sat
            self.h_re, self.h_im, div0 = divide_model(self.a_re, self.a_im, self.b, p)
            self.flags.div_by_zero |= div0
            updated = True
        self.pos = (cx, cy)
        self.frame_size = (fw, fh)
        self.last = StepResult(cx, cy, dx, dy, peak, psr, updated, r)
        return self.last

    def update(self, frame):
        """OpenCV-style: ``(ok, (x, y, w, h))`` with the initial box size."""
        res = self.step(frame)
        return True, box_at(res.cx, res.cy, self.size)
