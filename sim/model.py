# SPDX-License-Identifier: BSD-2-Clause
"""Bit-exact model of the PL tracker: one frame step, composed of the
per-component models in ``rtl/`` (each the single source of truth of its
function).

Per frame, with ``(cx, cy)`` the position the front end took for the frame
(the tracker's last result, taken up to the line where the big window begins):

1. grey of the window at ``(cx, cy)`` (clamped coordinates, ``rtl/stream``),
   ``params.grey_bits`` wide, sampled at the step ``2**k`` (``k = decim``):
   each window pixel the rounded mean of a cell of ``2**k x 2**k`` frame
   pixels (``rtl/stream/decim_model.py``), the window centred on the cell
   of ``(cx, cy)``;
2. preprocessing, 2-D FFT, ``P = F * Hc``, 2-D IFFT;
3. peak (first maximum in raster order), wrapped displacement, its
   sub-pixel offset (``rtl/peak_model.subpixel``), PSR;
4. with ``track``: the new full-resolution position
   (``rtl/position_model.new_coordinate``), clamped to the frame;
5. with ``update`` and ``psr >= psr_threshold`` (a threshold of 0 always
   passes): the window at the new position is preprocessed and transformed,
   A and B are updated by shifts and ``Hc = A / (B + reg)`` is recomputed.

The FFTs, the correlation product, the update and the division run either in
the numpy models or in their compiled copy, ``sim.kernel`` (bit-exact with
them, and several times faster); ``FixedTracker.model_path`` says which.

The control plane follows the PL's (``docs/core.md``, "Control plane"): the
clamps of a frame use the size of the last complete frame, the only one the
PL knows (so the first frame at a new size is clamped to the old one; its
result is not bit-exact, since the PL then reads stale big-window pixels,
and ``flags.size_changed`` says so); a position outside the frame is clamped
into it (``flags.pos_clamped``), as :meth:`FixedTracker.start_at` does with
INIT_POS.
"""

from dataclasses import dataclass, field

import numpy as np

from rtl.cmul_model import cmul_model
from rtl.fft.model import fft2d
from rtl.spec.gauss import gauss_table
from rtl.spec.params import FixedParams
from rtl.peak_model import displacement, peak_model, psr_model, subpixel
from rtl.position_model import (clamp_decim, coast_coordinate, fit_decim,
                                velocity_update)
from rtl.spec.regmap import (COAST_RATE_RESET, COAST_RATE_WIDTH, SCALE_LIMIT_RESET,
                              SCALE_LIMIT_WIDTH, SCALE_STEP_WIDTH, SIZE_FRAC, VELOCITY_WIDTH)
from rtl import scale_model as sm
from rtl.preproc_model import hann_table, log_lut, preprocess
from rtl.stream.grey_model import check_weights
from rtl.stream.decim_model import cell_grid, check_decim, decimated_size, window_cells
from rtl.stream.window_model import clamp_position
from rtl.update_model import divide_model, update_model
from sim import kernel as ckernel
from sw_ps.driver import psr_threshold_q, scale_margin_q
from sw_ps.init import InitConfig, box_sampling_step, init_filter, quantise_ab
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
    size_changed: bool = False
    pos_clamped: bool = False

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
    psr_frac: int = field(repr=False, default=FixedParams.psr_frac)
    #: the sampling step's log2 for the next frame (POSITION.decim: the
    #: scale search may have moved it) and the sub-pixel offsets
    k: int = 0
    sx: int = 0
    sy: int = 0
    #: STATUS.coasting and VELOCITY after the frame
    coasting: bool = False
    velocity: tuple = (0, 0)
    #: SCALE_STATE (z, n) and SIZE (Q.4 pixels) after the frame, and the
    #: scale that won (0 the current one, 1 down, 2 up)
    z: int = 1 << FixedParams.scale_frac
    n: int = 0
    size: tuple = (0, 0)
    scale_won: int = 0

    @property
    def psr_float(self):
        """The PSR as a number (the register is unsigned Q.psr_frac)."""
        return self.psr / (1 << self.psr_frac)


class _Coef:
    """A, B or Hc of a :class:`FixedTracker`, read as the Python models hold
    them: object arrays of Python ints.

    The kernel path stores the int64 arrays it computes and converts one on
    its first read after a change only: a conversion costs about a tenth of a
    kernel step, and a step reads none of them. What is read there is a copy:
    assign a new array rather than modifying one in place.
    """

    def __set_name__(self, owner, name):
        self.name = name

    def __get__(self, obj, owner=None):
        if obj is None:
            return self
        if self.name not in obj._coef:
            raise AttributeError(f"{self.name} is set by init() or load_coefficients()")
        if obj.model_path == "kernel":
            if self.name not in obj._coef_obj:
                obj._coef_obj[self.name] = obj._coef[self.name].astype(object)
            return obj._coef_obj[self.name]
        return obj._coef[self.name]

    def __set__(self, obj, value):
        if obj.model_path == "kernel":
            value = ckernel.as_int64(value, self.name)
        obj._coef[self.name] = value
        obj._coef_obj.pop(self.name, None)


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
    kernel : bool or None
        Run the FFTs, F*Hc, the update and the division in the compiled
        kernel (``sim.kernel``): None uses it if it builds, True requires it
        (RuntimeError if it does not), False keeps the numpy models.
    position_pass : str
        ``"centre"`` (the PL): the pass at the current scale moves the
        window and the scale candidates only choose the scale;
        ``"winner"``: a what-if in which the scale search's winning pass
        moves it (the PL's rule before the position was published after one
        pass; eval row ``mosse4k-hw-winner``).

    Attributes
    ----------
    model_path : str
        ``"kernel"`` or ``"python"``: the path taken (if None fell back to
        Python, ``sim.kernel.why_unavailable()`` says why).
    """

    name = "mosse4k-hw"
    a_re, a_im, b, h_re, h_im = _Coef(), _Coef(), _Coef(), _Coef(), _Coef()

    def __init__(self, params=None, *, psr_threshold=0.0, init_config=None,
                 grey_weights=None, track=True, update=True, kernel=None,
                 coast_threshold=0.0, coast_rate=COAST_RATE_RESET, adaptive=True,
                 scale_step=0, scale_limit=SCALE_LIMIT_RESET, scale_margin=0.0,
                 position_pass="centre"):
        if position_pass not in ("centre", "winner"):
            raise ValueError(f"position_pass={position_pass!r} must be 'centre' (the PL) or "
                             "'winner' (a what-if: the scale search's winner moves the window)")
        self.position_pass = position_pass
        if not (kernel is None or isinstance(kernel, bool)):
            raise TypeError(f"kernel must be None, True or False, got {kernel!r}")
        if kernel and not ckernel.available():
            raise RuntimeError(f"kernel=True but {ckernel.why_unavailable()}")
        self.model_path = "kernel" if kernel is not False and ckernel.available() else "python"
        self._coef, self._coef_obj = {}, {}
        self.params = params or FixedParams()
        if not isinstance(self.params, FixedParams):
            raise TypeError(f"params must be FixedParams, got {type(self.params).__name__}")
        if not isinstance(psr_threshold, (int, float)) or psr_threshold < 0:
            raise ValueError(f"psr_threshold={psr_threshold!r} must be a number >= 0")
        p = self.params
        self.psr_threshold_q = psr_threshold_q(psr_threshold, p)
        if not isinstance(coast_threshold, (int, float)) or coast_threshold < 0:
            raise ValueError(f"coast_threshold={coast_threshold!r} must be a number >= 0")
        self.coast_threshold_q = psr_threshold_q(coast_threshold, p)
        if (not isinstance(coast_rate, int) or isinstance(coast_rate, bool)
                or not 0 <= coast_rate < 1 << COAST_RATE_WIDTH):
            raise ValueError(f"coast_rate={coast_rate!r} must be an int in "
                             f"0..{(1 << COAST_RATE_WIDTH) - 1} (1/{1 << COAST_RATE_WIDTH})")
        self.coast_rate = coast_rate
        for name, v, bits in (("scale_step", scale_step, SCALE_STEP_WIDTH),
                              ("scale_limit", scale_limit, SCALE_LIMIT_WIDTH)):
            if not isinstance(v, int) or isinstance(v, bool) or not 0 <= v < 1 << bits:
                raise ValueError(f"{name}={v!r} must be an int in 0..{(1 << bits) - 1}")
        self.scale_step, self.scale_limit = scale_step, scale_limit
        self.scale_margin_field = scale_margin_q(scale_margin)       # SCALE.margin
        self.scale_margin_q = self.scale_margin_field << (p.psr_frac - sm.SCALE_MARGIN_FRAC)
        self.z, self.n = sm.one(p), 0
        self.box_size = (64, 64)    # BOX_SIZE, whole pixels
        self.size_q = (64 << SIZE_FRAC, 64 << SIZE_FRAC)    # SIZE
        self.adaptive = bool(adaptive)
        self.velocity = (0, 0)      # VELOCITY, Q.subpix_frac pixels a frame
        self.init_config = init_config or InitConfig()
        self.grey_weights = check_weights(grey_weights or p.grey_weights)
        self.track = bool(track)
        self.do_update = bool(update)
        self._lut = log_lut(p)
        self._hann = hann_table(p)
        self._g = gauss_table(p, half=True)
        self.flags = Flags()
        self.pos = None
        self.decim = 0
        self.size = None
        self.frame_size = None
        self.last = None

    # -- initialisation (PS side, then the PL derives Hc) --------------------

    def patch(self, frame, cx, cy):
        """The grey patch the PL hands to the PS (``params.grey_bits`` wide:
        uint8 or uint16)."""
        p = self.params
        return window_cells(frame, cx, cy, self.decim, p.patch_w, p.patch_h, self.grey_weights,
                            p.grey_bits)

    def load_coefficients(self, a_re, a_im, b):
        """Take A and B as written by the PS; derive Hc."""
        shape = (self.params.win_h, self.params.half_w)
        for name, arr in (("a_re", a_re), ("a_im", a_im), ("b", b)):
            if np.shape(arr) != shape:
                raise ValueError(f"{name} shape {np.shape(arr)} is not {shape}")
        self.a_re = np.array(a_re, dtype=object)
        self.a_im = np.array(a_im, dtype=object)
        self.b = np.array(b, dtype=object)
        self._divide()

    # -- the four functions, by the path taken ---------------------------------

    def _fft2d(self, re, im, inverse=False):
        if self.model_path == "kernel":
            return ckernel.fft2d(re, im, self.params, inverse)
        return fft2d(re, im, self.params, inverse=inverse)

    def _cmul(self, fr, fi):
        if self.model_path == "kernel":
            c = self._coef  # int64, as the kernel computed them
            return ckernel.cmul(fr, fi, c["h_re"], c["h_im"], self.params)
        return cmul_model(fr, fi, self.h_re, self.h_im, self.params)

    def _update(self, fr, fi):
        """A and B from the new window's half-plane spectrum."""
        p, hw = self.params, self.params.half_w
        c = self._coef
        fn = ckernel.update if self.model_path == "kernel" else update_model
        self.a_re, self.a_im, self.b, sat = fn(c["a_re"], c["a_im"], c["b"],
                                               fr[:, :hw], fi[:, :hw], self._g, p)
        self.flags.coef_saturated |= sat

    def _divide(self):
        """Hc = A / (B + reg)."""
        c = self._coef
        fn = ckernel.divide if self.model_path == "kernel" else divide_model
        self.h_re, self.h_im, div0 = fn(c["a_re"], c["a_im"], c["b"], self.params)
        self.flags.div_by_zero |= div0

    def init(self, frame, box, decim=None):
        """Initialise on ``box = (x, y, w, h)`` in ``frame``, at the sampling
        step ``2**decim`` (None: :func:`sw_ps.init.box_sampling_step`,
        as the PS driver chooses it)."""
        check_frame(frame)
        check_box(box, frame.shape)
        fh, fw = frame.shape[:2]
        self.frame_size = (fw, fh)
        cx, cy = clamp_position(*box_centre(box), fw, fh)
        self.pos = (cx, cy)
        self.velocity = (0, 0)
        if decim is None:
            decim = box_sampling_step(box, self.params) if self.adaptive else 0
        self.decim = fit_decim(check_decim(decim, self.params.decim_max), fw, fh)
        self.size = (float(box[2]), float(box[3]))
        self.box_size = (int(round(box[2])), int(round(box[3])))
        self._scale_reset()
        patch = self.patch(frame, cx, cy)
        a, b = init_filter(patch, self.params, self.init_config)
        ar, ai, bq, sat = quantise_ab(a, b, self.params)
        self.flags.coef_saturated |= sat
        self.load_coefficients(ar, ai, bq)
        return self

    # -- control plane ---------------------------------------------------------

    def start_at(self, x, y, decim=0):
        """COMMAND.start_at_init with INIT_POS ``(x, y, decim)``: the
        position and step (above ``decim_max``: ``decim_max``), clamped to
        the last complete frame when its size is known (the PL clamps them
        then, and sets FLAGS.pos_clamped if either moved)."""
        self.pos = (int(x), int(y))
        self.decim = clamp_decim(decim, self.params.decim_max)
        self.velocity = (0, 0)
        self._scale_reset()
        if self.frame_size is not None:
            self._into_frame(*self.frame_size)
        return self.pos

    def scale_registers(self):
        """The :func:`sw_ps.driver.start_tracking` arguments of this model's
        occlusion hold and scale search (raw register fields)."""
        return dict(coast_threshold=self.coast_threshold_q, coast_rate=self.coast_rate,
                    scale_step=self.scale_step, scale_limit=self.scale_limit,
                    scale_margin=self.scale_margin_field)

    def _scale_reset(self):
        """start_at_init: one cell per sample, no step taken, SIZE from
        BOX_SIZE."""
        self.z, self.n = sm.one(self.params), 0
        self.size_q = tuple(v << SIZE_FRAC for v in self.box_size)

    def _into_frame(self, fw, fh):
        """Clamp the position into a ``fw x fh`` frame, and the step to one
        with a whole cell in it (FLAGS.pos_clamped if either moves)."""
        pos = clamp_position(*self.pos, fw, fh)
        k = fit_decim(self.decim, fw, fh)
        if pos != self.pos or k != self.decim:
            self.flags.pos_clamped = True
            self.pos, self.decim = pos, k

    def _frame_complete(self, fw, fh):
        """The frame's size is known at its end: a change is flagged and the
        position brought into the new frame."""
        if self.frame_size is not None and self.frame_size != (fw, fh):
            self.flags.size_changed = True
        self.frame_size = (fw, fh)
        self._into_frame(fw, fh)

    # -- one frame -------------------------------------------------------------

    def _window(self, frame, cx, cy, z=None, cap=None):
        """The window centred on the cell of ``(cx, cy)`` at scale ``z``
        (None: one cell a sample), read from the big window captured around
        ``cap`` (:mod:`rtl.scale_model`)."""
        p, k = self.params, self.decim
        if z is None or z == sm.one(p):
            return window_cells(frame, cx, cy, k, p.win_w, p.win_h, self.grey_weights,
                                p.grey_bits)
        fcw, fch = decimated_size(frame.shape[1], frame.shape[0], k)
        cap = cap or (cx, cy)
        bounds = sm.big_bounds(cap[0] >> k, cap[1] >> k, fcw, fch, p)
        win = sm.scaled_window(
            lambda ys, xs: cell_grid(frame, ys, xs, k, self.grey_weights, p.grey_bits),
            cx >> k, cy >> k, z, p.win_w, p.win_h, bounds, p)
        return win.astype(np.uint8 if p.grey_bits == 8 else np.uint16)

    def _spectrum(self, frame, cx, cy, z=None, cap=None):
        x, st = preprocess(self._window(frame, cx, cy, z, cap), self.params, self._lut, self._hann)
        self.flags.pre_overflow |= st["overflow"]
        fr, fi, over = self._fft2d(x, np.zeros_like(x))
        self.flags.fft_overflow |= over
        return fr, fi

    def response(self, frame, cx, cy, z=None):
        """Correlation response (int64, real part of the IFFT) at a position
        (and a scale ``z``, None for one cell a sample)."""
        fr, fi = self._spectrum(frame, cx, cy, z)
        pr, pi, over = self._cmul(fr, fi)
        self.flags.cmul_overflow |= over
        rr, _, over = self._fft2d(pr, pi, inverse=True)
        self.flags.fft_overflow |= over
        return rr

    def _track_at(self, frame, cx, cy, z):
        """One tracking pass at scale ``z``: ``(r, peak, psr, dx, dy, sx, sy)``."""
        p = self.params
        r = self.response(frame, cx, cy, z)
        py, px, peak = peak_model(r)
        psr, _ = psr_model(r, py, px, p)
        dx, dy = displacement(px, py, p)
        sx, sy = subpixel(r, py, px, p)
        return r, peak, psr, dx, dy, sx, sy

    def _scale_passes(self, frame, cx, cy):
        """The tracking passes of a frame: at ``z``, then (with SCALE.step)
        at ``z_dn`` and ``z_up`` where allowed; ``(the pass that moves the
        window, its z, winner, the winner's z, direction)``
        (:mod:`rtl.scale_model`). The centre pass moves the window and the
        winner only chooses the scale; with ``position_pass="winner"`` (not
        the PL) the winner's pass moves it, the rule the PL had before."""
        p, k = self.params, self.decim
        passes, zs = [self._track_at(frame, cx, cy, self.z), None, None], [self.z, None, None]
        if self.scale_step:
            for i, (d, zc) in enumerate(zip((-1, 1), sm.candidates(self.z, self.scale_step)), 1):
                if sm.allowed(d, zc, self.n, k, self.scale_limit, p):
                    passes[i], zs[i] = self._track_at(frame, cx, cy, zc), zc
        won = sm.choose([q[2] if q else None for q in passes], self.scale_margin_q)
        moves = won if self.position_pass == "winner" else 0
        return passes[moves], zs[moves], won, zs[won], (0, -1, 1)[won]

    def step(self, frame):
        """Process one frame; returns a :class:`StepResult`."""
        if self.pos is None:
            raise RuntimeError("init() must be called before step()")
        check_frame(frame)
        p = self.params
        fh, fw = frame.shape[:2]
        # the PL clamps to the last complete frame's size (this one's is not known yet)
        kw, kh = self.frame_size or (fw, fh)
        cx, cy = self.pos
        (r, peak, psr, dx, dy, sx, sy), zp, won, zw, dirn = self._scale_passes(frame, cx, cy)
        k, f = self.decim, p.subpix_frac
        coasting = self.coast_threshold_q != 0 and psr < self.coast_threshold_q
        x0, y0 = cx, cy
        if self.track and coasting:
            vx, vy = self.velocity
            cx, cy = clamp_position(coast_coordinate(cx, vx, f), coast_coordinate(cy, vy, f),
                                    kw, kh)
        elif self.track:
            cx, cy = clamp_position(sm.scaled_coordinate(cx, k, dx, sx, zp, p),
                                    sm.scaled_coordinate(cy, k, dy, sy, zp, p), kw, kh)
            self.velocity = tuple(
                velocity_update(v, c1 - c0, self.coast_rate, f, COAST_RATE_WIDTH, VELOCITY_WIDTH)
                for v, c0, c1 in zip(self.velocity, (x0, y0), (cx, cy)))
        if coasting or not self.track:
            zw, dirn = self.z, 0      # the scale moves with the tracked peak only
        updated = False
        if self.do_update and psr >= self.psr_threshold_q and not coasting:
            fr, fi = self._spectrum(frame, cx, cy, zw, (x0, y0))
            self._update(fr, fi)
            self._divide()
            updated = True
        self.n += dirn
        self.size_q = sm.size_after(self.size_q, dirn, self.scale_step)
        self.z, self.decim = sm.renormalise(zw, k, p)
        self.pos = (cx, cy)
        self._frame_complete(fw, fh)
        self.last = StepResult(cx, cy, dx, dy, peak, psr, updated, r, psr_frac=p.psr_frac,
                               k=self.decim,
                               sx=sx, sy=sy, coasting=coasting, velocity=self.velocity,
                               z=self.z, n=self.n, size=self.size_q, scale_won=won)
        return self.last

    def update(self, frame):
        """OpenCV-style: ``(ok, (x, y, w, h))``; the box has the initial
        size, scaled by the scale search when it is on (SIZE)."""
        res = self.step(frame)
        return True, box_at(res.cx, res.cy, self.box_now())

    def box_now(self):
        """The box size the tracker reports: SIZE with the scale search on,
        else the initial box's."""
        return sm.reported_size(self.size_q, self.scale_step, self.size)
