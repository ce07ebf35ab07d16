# SPDX-License-Identifier: BSD-2-Clause
"""float64 building blocks of MOSSE shared by the PS initialisation and the
float reference tracker.

The scaling conventions are the fixed-point ones, so that every float
quantity is directly comparable with its fixed-point counterpart:

* ``F = fft2(x) / (W*H)`` (the FFT core scales by 1/2 per stage);
* ``G = fft2(g) / 2**gauss_shift`` with ``g`` peaked at the window origin;
* ``A = G * conj(F)``, ``B = F * conj(F)``, ``Hc = A / (B + reg)`` (the
  paper's ``H*``);
* response ``r = real(ifft2(F * Hc)) * 2**gauss_shift`` (peak about one);
  with several feature channels ``c`` (``F`` of shape ``(C, H, W)``),
  ``A_c = G * conj(F_c)``, one ``B = sum_c F_c * conj(F_c)`` and
  ``r = real(ifft2(sum_c F_c * Hc_c)) * 2**gauss_shift``.
"""

import numpy as np

from rtl.spec.gauss import gauss_response, gauss_spectrum

__all__ = ["luma", "preprocess_float", "standardise_float", "gradient_magnitude",
           "hann_float", "fft_scaled", "filter_from_ab", "response_float",
           "response_channels", "psr_float", "gauss_canvas", "gauss_spectrum",
           "gauss_response"]

#: Rec. 601 luma weights, the float grey of the reference.
LUMA = (0.299, 0.587, 0.114)


def luma(rgb):
    """float64 grey of an RGB image (channel order R, G, B)."""
    c = np.asarray(rgb, dtype=np.float64)
    return c[..., 0] * LUMA[0] + c[..., 1] * LUMA[1] + c[..., 2] * LUMA[2]


def hann_float(params):
    return np.outer(np.hanning(params.win_h), np.hanning(params.win_w))


def preprocess_float(grey, params):
    """log(x+1), then :func:`standardise_float` (zero mean and unit
    variance, the 2-D Hanning window).

    A window whose log-domain standard deviation is below one step of the
    fixed-point log LUT is flat and gives zeros (no division by ~0).
    """
    g = np.asarray(grey, dtype=np.float64)
    if g.shape != (params.win_h, params.win_w):
        raise ValueError(f"window shape {g.shape} is not ({params.win_h}, {params.win_w})")
    return standardise_float(np.log1p(g), params)


def standardise_float(x, params):
    """Zero mean and unit variance, then the 2-D Hanning window.

    Parameters
    ----------
    x : numpy.ndarray
        One feature channel, shape ``(win_h, win_w)``.
    params : FixedParams

    Returns
    -------
    numpy.ndarray
        float64, zeros when the standard deviation of ``x`` is below
        ``2**-params.log_frac`` (one step of the log LUT: a flat window,
        and no division by ~0).
    """
    x = np.asarray(x, dtype=np.float64)
    s = x.std()
    if s < 2.0 ** -params.log_frac:
        return np.zeros_like(x)
    return (x - x.mean()) / s * hann_float(params)


def gradient_magnitude(grey):
    """``|gx| + |gy|`` of a grey window by central differences.

    ``gx[i, j] = (x[i, j+1] - x[i, j-1]) / 2`` and likewise down the rows,
    with the window's edge replicated, so a border row or column takes half
    its one-sided difference (the window is all the tracker cuts: nothing
    outside it is read).

    Parameters
    ----------
    grey : numpy.ndarray
        2-D grey (any units).

    Returns
    -------
    numpy.ndarray
        float64, the shape of ``grey``.
    """
    p = np.pad(np.asarray(grey, dtype=np.float64), 1, mode="edge")
    gx = (p[1:-1, 2:] - p[1:-1, :-2]) / 2.0
    gy = (p[2:, 1:-1] - p[:-2, 1:-1]) / 2.0
    return np.abs(gx) + np.abs(gy)


def fft_scaled(x, params):
    return np.fft.fft2(x) / float(params.n_pixels)


def filter_from_ab(a, b, params):
    """``Hc = A / (B + reg)``; zero where the denominator is not positive."""
    d = b + params.reg
    out = np.zeros_like(a, dtype=np.complex128)
    ok = d > 0
    out[ok] = a[ok] / d[ok]
    return out


def response_float(f, hc, params):
    return np.real(np.fft.ifft2(f * hc)) * float(1 << params.gauss_shift)


def response_channels(f, hc, params):
    """The response of several channels: ``sum_c F_c * Hc_c`` in the
    frequency domain, then one inverse FFT (the inverse is linear, so this
    is the sum of the per-channel responses at a single transform's cost).

    Parameters
    ----------
    f, hc : numpy.ndarray
        complex, shape ``(C, win_h, win_w)``.
    params : FixedParams
    """
    return np.real(np.fft.ifft2(np.sum(f * hc, axis=0))) * float(1 << params.gauss_shift)


def psr_float(r, params):
    """``(py, px, peak, psr)`` with the fixed-point model's definitions."""
    k = int(np.argmax(r))
    py, px = divmod(k, r.shape[1])
    h = params.psr_exclude // 2
    mask = np.ones(r.shape, dtype=bool)
    rows = (py + np.arange(-h, h + 1)) % r.shape[0]
    cols = (px + np.arange(-h, h + 1)) % r.shape[1]
    mask[np.ix_(rows, cols)] = False
    side = r[mask]
    sd = side.std()
    psr = 0.0 if sd == 0 else max(0.0, (r[py, px] - side.mean()) / sd)
    return py, px, float(r[py, px]), float(psr)


def gauss_canvas(params, ph, pw):
    """``g`` peaked at the centre ``(pw//2, ph//2)`` of a ``ph x pw`` canvas.

    Cropping the window out of the middle of the canvas and rolling it by
    ``(-H/2, -W/2)`` gives :func:`rtl.spec.gauss.gauss_response`; warping the canvas
    first gives the perturbed ``g_i`` of the initialisation.
    """
    s = float(params.gauss_sigma)
    yy = np.arange(ph) - ph // 2
    xx = np.arange(pw) - pw // 2
    return np.exp(-(yy[:, None] ** 2 + xx[None, :] ** 2) / (2 * s * s))
