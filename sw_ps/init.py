# SPDX-License-Identifier: BSD-2-Clause
"""PS-side filter initialisation (eq. 4 of the paper) and fixed-point conversion.

Input: the ``patch_h x patch_w`` grey patch (96x96 for a 64x64 window) that
the PL captured around the initial position, ``params.grey_bits`` wide
(uint8, or uint16 for 10-bit grey). It is taken in 8-bit units
(``g / 2**(grey_bits - 8)``, :func:`rtl.stream.grey_model.grey_units`), the
argument of the PL's log LUT, so ``log(1 + g)`` below is the LUT's function
at every width (without its rounding: the warped samples fall between grey
levels). For ``i = 0 .. n-1``:

* ``i = 0`` is the patch itself; every other sample is a random affine warp
  (rotation, scale and translation drawn from a seeded generator) about the
  patch centre, by ``cv2.warpAffine`` on float64 data (never uint8: the crop
  is 0..255 already, and rescaling it into uint8 wraps around);
* the desired response gets the same warp: a Gaussian on the patch canvas
  centred on the target, warped, then cut and rolled to the window origin;
* the centre window of both is cut, the image sample is preprocessed, and
  ``A += G_i conj(F_i)``, ``B += F_i conj(F_i)`` (both from the preprocessed
  sample).

``A`` and ``B`` are the means over the samples. :func:`quantise_ab` converts
their Hermitian half plane to the PL's format (signed, ``coef_frac``
fractional bits, round to nearest, saturated).
"""

import math

import cv2
import numpy as np

from rtl.spec.params import FixedParams
from rtl.stream.grey_model import check_grey, grey_units
from .float_ref import fft_scaled, gauss_canvas, preprocess_float

__all__ = ["InitConfig", "init_filter", "init_from_grey", "init_from_features", "quantise",
           "quantise_ab",
           "dequantise", "sampling_step", "box_sampling_step",
           "WINDOW_PER_TARGET"]


class InitConfig:
    """Perturbations of the initialisation.

    Parameters
    ----------
    n_samples : int
        Number of training samples including the unperturbed one.
    max_rotation_deg : float
    max_scale : float
        Scale drawn from ``[1 - max_scale, 1 + max_scale]``.
    max_translation : float
        Pixels, each axis.
    seed : int
    """

    def __init__(self, n_samples=32, max_rotation_deg=8.0, max_scale=0.06,
                 max_translation=1.5, seed=0):
        if not isinstance(n_samples, int) or n_samples < 1:
            raise ValueError(f"n_samples={n_samples!r} must be a positive int")
        for name, v, hi in (("max_rotation_deg", max_rotation_deg, 45.0),
                            ("max_scale", max_scale, 0.5),
                            ("max_translation", max_translation, 16.0)):
            if not isinstance(v, (int, float)) or not 0 <= v <= hi:
                raise ValueError(f"{name}={v!r} must be in 0..{hi}")
        if not isinstance(seed, int):
            raise TypeError(f"seed={seed!r} must be an int")
        self.n_samples = n_samples
        self.max_rotation_deg = float(max_rotation_deg)
        self.max_scale = float(max_scale)
        self.max_translation = float(max_translation)
        self.seed = seed

    def warps(self, centre):
        """The 2x3 affine matrices (the first is the identity)."""
        rng = np.random.default_rng(self.seed)
        out = [np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])]
        for _ in range(self.n_samples - 1):
            ang = rng.uniform(-self.max_rotation_deg, self.max_rotation_deg)
            sc = rng.uniform(1 - self.max_scale, 1 + self.max_scale)
            tx, ty = rng.uniform(-self.max_translation, self.max_translation, 2)
            m = cv2.getRotationMatrix2D(centre, ang, sc)
            m[0, 2] += tx
            m[1, 2] += ty
            out.append(m)
        return out


#: The window side a target should fill, relative to the target's
#: geometric mean size: a little padding (float what-if runs of issue 14:
#: 2-2.5x as in KCF/DSST drifted with the background; 1.25x tracked best).
WINDOW_PER_TARGET = 1.25


def sampling_step(box_w, box_h, params=None):
    """``INIT_POS.decim`` for a target of ``box_w x box_h`` pixels: the
    power-of-two step ``2**k`` that makes ``WINDOW_PER_TARGET * sqrt(w*h)``
    closest (in log2) to the window's ``sqrt(win_w * win_h)``, within
    ``0 .. params.decim_max`` (16 to 1000 px at 4K with a 64x64 window)."""
    p = params or FixedParams()
    for name, v in (("box_w", box_w), ("box_h", box_h)):
        if not isinstance(v, (int, float, np.integer, np.floating)) or not v > 0:
            raise ValueError(f"{name}={v!r} must be a positive number")
    want = WINDOW_PER_TARGET * math.sqrt(float(box_w) * float(box_h))
    k = round(math.log2(want / math.sqrt(p.win_w * p.win_h)))
    return int(min(max(k, 0), p.decim_max))


def box_sampling_step(box, params=None):
    """:func:`sampling_step` of an ``(x, y, w, h)`` box as the PS driver is
    given it: the size in whole pixels (the models use this, so that they
    start at the step the driver writes to ``INIT_POS.decim``)."""
    return sampling_step(int(round(box[2])), int(round(box[3])), params)


def _check_shape(patch, params):
    if np.shape(patch) != (params.patch_h, params.patch_w):
        raise ValueError(f"patch shape {np.shape(patch)} is not "
                         f"({params.patch_h}, {params.patch_w})")


def init_filter(patch, params=None, config=None):
    """float64 ``A`` (complex) and ``B`` (real), full plane ``(win_h, win_w)``.

    Parameters
    ----------
    patch : numpy.ndarray
        The patch as the PS reads it: ``params.grey_bits``-bit grey (uint8
        for 8, uint16 for 10), shape ``(patch_h, patch_w)``.
    params : FixedParams
    config : InitConfig
    """
    params = params or FixedParams()
    check_grey(patch, params.grey_bits, "patch")
    _check_shape(patch, params)
    return init_from_grey(grey_units(patch, params.grey_bits), params, config)


def init_from_grey(grey, params=None, config=None):
    """:func:`init_filter` on a float64 grey patch in 8-bit units (0..255):
    the float reference's unrounded grey, or an integer patch already
    scaled by :func:`rtl.stream.grey_model.grey_units`."""
    params = params or FixedParams()
    a, b = init_from_features(grey, lambda w: preprocess_float(w, params)[None], params, config)
    return a[0], b


def init_from_features(grey, features, params=None, config=None):
    """:func:`init_from_grey` for any feature channels.

    The same augmentation (``config.warps``: the same warps of the patch and
    of the Gaussian canvas, the centre window cut and rolled), with the
    preprocessed window replaced by ``features`` of the warped window:
    ``A_c`` is the mean of ``G_i conj(F_ic)``, the one ``B`` the mean of
    ``sum_c F_ic conj(F_ic)``.

    Parameters
    ----------
    grey : numpy.ndarray
        float64 patch in 8-bit units, shape ``(patch_h, patch_w)``.
    features : callable
        ``features(window) -> (C, win_h, win_w)`` preprocessed channels of a
        ``(win_h, win_w)`` grey window.
    params : FixedParams
    config : InitConfig

    Returns
    -------
    a : numpy.ndarray
        complex, ``(C, win_h, win_w)``.
    b : numpy.ndarray
        real, ``(win_h, win_w)``.
    """
    params = params or FixedParams()
    config = config or InitConfig()
    _check_shape(grey, params)
    ph, pw = params.patch_h, params.patch_w
    W, H = params.win_w, params.win_h
    oy, ox = (ph - H) // 2, (pw - W) // 2
    src = np.asarray(grey, dtype=np.float64)
    canvas = gauss_canvas(params, ph, pw)
    gshift = float(1 << params.gauss_shift)
    a, b = 0.0, 0.0
    for m in config.warps((pw / 2.0, ph / 2.0)):
        img = cv2.warpAffine(src, m, (pw, ph), flags=cv2.INTER_LINEAR,
                             borderMode=cv2.BORDER_REFLECT)
        gw = cv2.warpAffine(canvas, m, (pw, ph), flags=cv2.INTER_LINEAR,
                            borderMode=cv2.BORDER_CONSTANT, borderValue=0.0)
        f = fft_scaled(features(img[oy:oy + H, ox:ox + W]), params)
        g = np.roll(gw[oy:oy + H, ox:ox + W], (-(H // 2), -(W // 2)), axis=(0, 1))
        a = a + np.fft.fft2(g) / gshift * np.conj(f)
        b = b + np.sum(np.real(f * np.conj(f)), axis=0)
    n = float(config.n_samples)
    return a / n, b / n


def quantise(x, frac, width):
    """Round float64 values to signed fixed point (exact; saturated).

    Scaling by ``2**frac`` is exact in float64, and so is rounding to the
    nearest integer, so the result is the exactly rounded value.

    Returns
    -------
    object array of Python ints, and whether any value saturated.
    """
    x = np.asarray(x, dtype=np.float64)
    if not np.all(np.isfinite(x)):
        raise ValueError("cannot quantise non-finite values")
    lo, hi = -(1 << (width - 1)), (1 << (width - 1)) - 1
    out = np.empty(x.shape, dtype=object)
    over = False
    for idx, v in np.ndenumerate(np.rint(np.ldexp(x, frac))):
        q = int(v)
        if q > hi or q < lo:
            over = True
            q = min(max(q, lo), hi)
        out[idx] = q
    return out, over


def dequantise(q, frac):
    """float64 of fixed-point ints (for error measurement)."""
    return np.array([math.ldexp(int(v), -frac) for v in np.asarray(q).flat]).reshape(np.shape(q))


def quantise_ab(a, b, params):
    """Half-plane ``(A_re, A_im, B)`` in the PL's fixed-point format."""
    hw = params.half_w
    ar, o1 = quantise(np.real(a[:, :hw]), params.coef_frac, params.coef_width)
    ai, o2 = quantise(np.imag(a[:, :hw]), params.coef_frac, params.coef_width)
    bq, o3 = quantise(b[:, :hw], params.coef_frac, params.coef_width)
    return ar, ai, bq, o1 or o2 or o3
