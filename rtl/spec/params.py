# SPDX-License-Identifier: BSD-2-Clause
"""The one frozen set of word widths, scalings and rounding modes.

Every bit-exact model in ``rtl/`` and ``sim/`` and every Amaranth component
takes its widths from a :class:`FixedParams`. ``docs/fixed_point.md`` lists
the fields with their meaning; the defaults follow the paper (32-bit FFT data,
64-bit coefficients with a sign bit and 63 fractional bits, eta = 1/8).
"""

import dataclasses
import math
from collections import namedtuple
from dataclasses import dataclass

from .fixed import ROUNDING_MODES

__all__ = ["FixedParams", "is_pow2", "ilog2", "check_window", "check_frame_limits",
           "check_grey_bits", "grey_format", "GreyFormat", "GREY_BITS", "GREY_WEIGHT_BITS",
           "CHANNEL_BITS",
           "MIN_WINDOW", "MAX_WINDOW",
           "MAX_FRAME_WIDTH", "MAX_FRAME_HEIGHT", "X_WIDTH", "Y_WIDTH", "COORD_WIDTH",
           "BOX_SIZE_WIDTH"]

#: Sides of the tracking window (the FFT sizes): powers of two in this range.
MIN_WINDOW, MAX_WINDOW = 8, 1024

#: Longest line in pixels (4 a beat) and most lines that the video front end
#: can be elaborated for (its ``max_width``/``max_height``; the ZCU104 build
#: uses 4096 x 2160). Every port, signal and register field that holds a
#: column, row, frame size or position has the width these need, whatever
#: the elaborated maximum.
MAX_FRAME_WIDTH = 8188
MAX_FRAME_HEIGHT = 4095
#: The largest frame the ZCU104 build (``MosseTracker``'s default) is
#: elaborated for; a larger frame is a framing error there.
BUILD_MAX_WIDTH = 4096
BUILD_MAX_HEIGHT = 2160
#: Unsigned width of a column (and of a frame width), of a row (and height).
X_WIDTH = MAX_FRAME_WIDTH.bit_length()
Y_WIDTH = MAX_FRAME_HEIGHT.bit_length()
#: Signed window coordinates: a window may reach up to a window side
#: (``MAX_WINDOW < 2**X_WIDTH``) beyond either frame edge, so the magnitude
#: needs one bit more than a column, plus the sign.
COORD_WIDTH = max(X_WIDTH, Y_WIDTH) + 2
#: Width and height of the drawn box (``BOX_SIZE``): up to 4095 pixels.
BOX_SIZE_WIDTH = 12


#: The grey widths the datapath can be elaborated for (``FixedParams.grey_bits``).
GREY_BITS = (8, 10)
#: The grey weights are unsigned, in units of ``2**-GREY_WEIGHT_BITS``.
GREY_WEIGHT_BITS = 8
#: Width of an RGB channel of the video.
CHANNEL_BITS = 8

#: Everything that follows from a grey width (:func:`grey_format`).
GreyFormat = namedtuple("GreyFormat", "bits max shift half unit_shift lut_depth bytes dtype")


def check_grey_bits(v, name="grey_bits"):
    """Raise ``ValueError`` unless ``v`` is one of :data:`GREY_BITS`."""
    if not isinstance(v, int) or isinstance(v, bool) or v not in GREY_BITS:
        raise ValueError(f"{name}={v!r} must be one of {', '.join(map(str, GREY_BITS))}")
    return v


def grey_format(bits):
    """The derived values of a grey width ``bits`` (one of :data:`GREY_BITS`).

    The weighted sum ``s = wr*R + wg*G + wb*B`` of 8-bit channels and 8-bit
    weights in 1/256 is 16 bits wide until it saturates (``s / 256`` is the
    exact grey in 8-bit units); the grey keeps its top ``bits`` bits,
    ``min(max, (s + half) >> shift)``.

    Returns
    -------
    GreyFormat
        ``bits``; ``max`` (``2**bits - 1``, the saturated grey); ``shift``
        (``16 - bits``) and ``half`` (``2**(shift - 1)``, round half up);
        ``unit_shift`` (``bits - 8``: one 8-bit grey step is
        ``2**unit_shift`` steps, the unit the log LUT works in); ``lut_depth``
        (``2**bits`` entries); ``bytes`` (1 or 2, a pixel in memory and in the
        PS patch) and the numpy ``dtype`` name of a grey array.
    """
    check_grey_bits(bits)
    shift = GREY_WEIGHT_BITS + CHANNEL_BITS - bits
    nbytes = (bits + 7) // 8
    return GreyFormat(bits=bits, max=(1 << bits) - 1, shift=shift, half=1 << (shift - 1),
                      unit_shift=bits - CHANNEL_BITS, lut_depth=1 << bits, bytes=nbytes,
                      dtype=f"uint{8 * nbytes}")


def is_pow2(n):
    return isinstance(n, int) and not isinstance(n, bool) and n > 0 and (n & (n - 1)) == 0


def check_window(name, v):
    """Raise ``ValueError`` unless ``v`` is a tracking-window side: a power
    of two from :data:`MIN_WINDOW` to :data:`MAX_WINDOW` (``name`` is the
    argument's name for the message)."""
    if not is_pow2(v) or not MIN_WINDOW <= v <= MAX_WINDOW:
        raise ValueError(f"{name}={v!r} must be a power of two from {MIN_WINDOW} to {MAX_WINDOW}")


def check_frame_limits(max_width, max_height, ppc=4):
    """Check the largest frame a video input is elaborated for: ``max_width``
    a multiple of ``ppc`` from ``2*ppc`` to :data:`MAX_FRAME_WIDTH`,
    ``max_height`` from 1 to :data:`MAX_FRAME_HEIGHT` (``TypeError`` for a
    non-int, ``ValueError`` out of range)."""
    for name, v in (("max_width", max_width), ("max_height", max_height)):
        if not isinstance(v, int) or isinstance(v, bool):
            raise TypeError(f"{name}={v!r} must be an int")
    if max_width % ppc or not 2 * ppc <= max_width <= MAX_FRAME_WIDTH:
        raise ValueError(f"max_width={max_width!r} must be a multiple of {ppc} in "
                         f"{2 * ppc}..{MAX_FRAME_WIDTH}")
    if not 1 <= max_height <= MAX_FRAME_HEIGHT:
        raise ValueError(f"max_height={max_height!r} must be in 1..{MAX_FRAME_HEIGHT}")


def ilog2(n):
    if not is_pow2(n):
        raise ValueError(f"{n!r} is not a power of two")
    return n.bit_length() - 1


@dataclass(frozen=True)
class FixedParams:
    """Word widths and rounding of the PL datapath.

    Parameters
    ----------
    win_w, win_h : int
        Tracking window, powers of two from 8 to 1024 (the FFT sizes).
        The big window (used by the update) is ``2*win_w x 2*win_h``.
    grey_weights : tuple of 3 int
        Default integer weights (R, G, B) of the grey conversion, in 1/256.
        The RTL holds them in ``GREY_WEIGHTS``; this is its reset value
        (:func:`rtl.spec.regmap.registers`).
    grey_bits : int
        Width of the grey pixel, 8 or 10 (:data:`GREY_BITS`): the front end's
        conversion, the big-window buffer, the log LUT's address
        (``2**grey_bits`` entries) and the PS patch. :attr:`grey` holds the
        derived values (:func:`grey_format`).
    log_frac : int
        Fractional bits of the log LUT output ``round(ln(1+g') * 2**log_frac)``,
        ``g'`` the grey in 8-bit units (``g / 2**(grey_bits - 8)``), so that
        the LUT's output range does not depend on ``grey_bits``.
    hann_bits : int
        The Hanning ROM holds ``round(w * 2**hann_bits)``, unsigned.
    inv_frac : int
        Fractional bits of the normalisation reciprocal.
    pre_rounding : str
        Rounding of the preprocessed sample.
    fft_width : int
        Real and imaginary width of the FFT data path (and of the window
        samples). Inputs use ``fft_width - 8`` fractional bits.
    twiddle_width : int
        Signed twiddle width; twiddles use ``twiddle_width - 2`` fractional bits
        so that +1 is exact.
    fft_rounding : str
        Rounding of every FFT stage (butterfly scaling and twiddle products).
    fft_row_scaling, fft_col_scaling : tuple of int or None
        Per butterfly stage right shift (0 or 1) of the row and column
        transforms; ``None`` means 1 at every stage (1/N overall). The inverse
        uses the same schedule.
    coef_width, coef_frac : int
        A and B: signed, ``coef_frac`` fractional bits (paper: 64, 63).
    h_width, h_frac : int
        The stored filter ``Hc = A / (B + reg)``: signed, saturated symmetric.
    gauss_sigma : float
        Sigma of the desired response, in pixels.
    gauss_frac : int
        Fractional bits of the stored Gaussian spectrum ``G / 2**gauss_shift``.
    reg : float
        Regularisation added to B before the division, in units of B.
    eta_shift : int
        Learning rate ``eta = 2**-eta_shift`` (paper: 1/8).
    cmul_rounding : str
        Rounding of the correlation product F * Hc.
    psr_exclude : int
        Side of the square (odd) around the peak excluded from the sidelobe.
    psr_frac : int
        Fractional bits of the PSR output (unsigned, ``psr_width`` bits):
        ``PSR`` and ``PSR_THRESHOLD`` count in units of ``1 / psr_scale``.
    psr_width : int
    decim_max : int
        Largest log2 of the sampling step (the size-adaptive window): the
        front end can average ``2**k x 2**k`` frame pixels into one window
        pixel for ``k = 0 .. decim_max`` (``INIT_POS.decim``). Sets the width
        of the front end's cell accumulators.
    subpix_frac : int
        Fractional bits of the sub-pixel peak offset (a 3-point parabola per
        axis, in window pixels, :func:`rtl.peak_model.subpixel_model`).
    scale_frac : int
        Fractional bits of the scale ``z`` (window sample step in cells,
        :mod:`rtl.scale_model`).
    bilin_frac : int
        Fractional bits of the bilinear weights of a window read at a scale
        (at most ``scale_frac``).
    """

    win_w: int = 64
    win_h: int = 64
    grey_weights: tuple = (77, 150, 29)
    grey_bits: int = 8
    log_frac: int = 14
    hann_bits: int = 18
    inv_frac: int = 36
    pre_rounding: str = "half_up"
    fft_width: int = 32
    twiddle_width: int = 18
    fft_rounding: str = "convergent"
    fft_row_scaling: tuple = None
    fft_col_scaling: tuple = None
    coef_width: int = 64
    coef_frac: int = 63
    h_width: int = 64
    h_frac: int = 32
    gauss_sigma: float = 2.0
    gauss_frac: int = 30
    reg: float = 2.0 ** -26
    eta_shift: int = 3
    cmul_rounding: str = "half_up"
    psr_exclude: int = 11
    psr_frac: int = 16
    psr_width: int = 32
    decim_max: int = 4
    subpix_frac: int = 4
    scale_frac: int = 12
    bilin_frac: int = 5

    def __post_init__(self):
        for name in ("win_w", "win_h"):
            check_window(name, getattr(self, name))
        w = self.grey_weights
        if (not isinstance(w, tuple) or len(w) != 3
                or not all(isinstance(x, int) and 0 <= x <= 255 for x in w)):
            raise ValueError(f"grey_weights={w!r} must be a tuple of three ints in 0..255")
        check_grey_bits(self.grey_bits)
        ints = dict(log_frac=(4, 14), hann_bits=(8, 18), inv_frac=(8, 40),
                    fft_width=(12, 32), twiddle_width=(8, 30), coef_width=(32, 64),
                    coef_frac=(16, 63), h_width=(32, 64), h_frac=(8, 62),
                    gauss_frac=(8, 40), eta_shift=(1, 8), psr_frac=(0, 24),
                    psr_width=(8, 48), psr_exclude=(1, 63),
                    decim_max=(0, 6), subpix_frac=(1, 8), scale_frac=(8, 14),
                    bilin_frac=(1, 8))
        for name, (lo, hi) in ints.items():
            v = getattr(self, name)
            if not isinstance(v, int) or isinstance(v, bool) or not lo <= v <= hi:
                raise ValueError(f"{name}={v!r} must be an int in {lo}..{hi}")
        if self.bilin_frac > self.scale_frac:
            raise ValueError(f"bilin_frac={self.bilin_frac} must not exceed "
                             f"scale_frac={self.scale_frac}")
        if self.coef_frac >= self.coef_width:
            raise ValueError(f"coef_frac={self.coef_frac} must be below coef_width={self.coef_width}")
        if self.h_frac >= self.h_width:
            raise ValueError(f"h_frac={self.h_frac} must be below h_width={self.h_width}")
        if self.psr_exclude % 2 != 1 or self.psr_exclude >= min(self.win_w, self.win_h):
            raise ValueError(f"psr_exclude={self.psr_exclude} must be odd and smaller than the window")
        for name in ("pre_rounding", "fft_rounding", "cmul_rounding"):
            v = getattr(self, name)
            if v not in ROUNDING_MODES:
                raise ValueError(f"{name}={v!r} is not one of {ROUNDING_MODES}")
        for name, n in (("fft_row_scaling", self.win_w), ("fft_col_scaling", self.win_h)):
            v = getattr(self, name)
            if v is None:
                continue
            if (not isinstance(v, tuple) or len(v) != ilog2(n)
                    or not all(s in (0, 1) for s in v)):
                raise ValueError(f"{name}={v!r} must be None or a tuple of {ilog2(n)} shifts of 0 or 1")
        if not (isinstance(self.gauss_sigma, (int, float)) and 0.25 <= self.gauss_sigma <= min(self.win_w, self.win_h) / 4):
            raise ValueError(f"gauss_sigma={self.gauss_sigma!r} must be in 0.25..window/4")
        if not (isinstance(self.reg, (int, float)) and 0.0 <= self.reg < 1.0):
            raise ValueError(f"reg={self.reg!r} must be in [0, 1)")
        # The coefficient update converts products exactly into Q.coef_frac.
        if self.gauss_frac + self.fft_frac > self.coef_frac or 2 * self.fft_frac > self.coef_frac:
            raise ValueError("gauss_frac + fft_frac and 2*fft_frac must not exceed coef_frac")
        if self.gauss_frac + self.fft_frac + self.eta_shift > self.coef_frac + 64:
            raise ValueError("inconsistent gauss_frac")

    @classmethod
    def from_dict(cls, d):
        """Build from a mapping, rejecting unknown keys by name."""
        known = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(d) - known)
        if unknown:
            raise ValueError(f"unknown parameter(s) {unknown}; known: {sorted(known)}")
        return cls(**d)

    def replace(self, **kw):
        """Return a copy with some fields changed (unknown names rejected)."""
        known = {f.name for f in dataclasses.fields(self)}
        unknown = sorted(set(kw) - known)
        if unknown:
            raise ValueError(f"unknown parameter(s) {unknown}; known: {sorted(known)}")
        return dataclasses.replace(self, **kw)

    # Derived quantities (no freedom: functions of the fields above).

    @property
    def n_pixels(self):
        return self.win_w * self.win_h

    @property
    def big_w(self):
        return 2 * self.win_w

    @property
    def big_h(self):
        return 2 * self.win_h

    @property
    def patch_w(self):
        """Width of the patch handed to the PS (96 for a 64 window)."""
        return 3 * self.win_w // 2

    @property
    def patch_h(self):
        return 3 * self.win_h // 2

    @property
    def half_w(self):
        """Columns of the Hermitian half plane (u = 0 .. win_w/2)."""
        return self.win_w // 2 + 1

    @property
    def n_coef(self):
        """Entries of A, B and Hc: the half plane ``win_h x (win_w/2 + 1)``."""
        return self.win_h * self.half_w

    @property
    def fft_frac(self):
        """Fractional bits of FFT input samples (Q7.(width-8))."""
        return self.fft_width - 8

    @property
    def twiddle_frac(self):
        return self.twiddle_width - 2

    @property
    def row_scaling(self):
        return self.fft_row_scaling or (1,) * ilog2(self.win_w)

    @property
    def col_scaling(self):
        return self.fft_col_scaling or (1,) * ilog2(self.win_h)

    @property
    def gauss_shift(self):
        """G is stored as ``G / 2**gauss_shift`` so that it is below one.

        ``max G = G[0, 0] = sum(g)``, about ``2*pi*sigma**2``.
        """
        from .gauss import gauss_dc
        return max(0, math.floor(math.log2(gauss_dc(self))) + 1)

    @property
    def cmul_shift(self):
        """Right shift of F * Hc back to the FFT format; multiplies by
        ``2**gauss_shift`` so that the response peak is about one."""
        return self.h_frac - self.gauss_shift

    @property
    def psr_scale(self):
        """The PSR of 1.0 as the PSR outputs and registers hold it:
        ``2**psr_frac``."""
        return 1 << self.psr_frac

    @property
    def reg_q(self):
        return int(round(self.reg * (1 << self.coef_frac)))

    @property
    def grey(self):
        """The derived values of ``grey_bits`` (:func:`grey_format`)."""
        return grey_format(self.grey_bits)

    @property
    def log_width(self):
        """Unsigned width of a log LUT entry: the largest is
        ``ln(1 + grey.max / 2**grey.unit_shift) * 2**log_frac`` (``ln 256`` for
        8 bits, ``ln 256.75`` for 10: 17 bits at ``log_frac = 14`` both)."""
        g = self.grey
        top = math.log1p(g.max / (1 << g.unit_shift))
        return int(math.ceil(math.log2(top * (1 << self.log_frac) + 1)))
