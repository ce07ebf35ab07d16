# SPDX-License-Identifier: BSD-2-Clause
"""Bit-exact model of RGB to grey.

``grey = min(gmax, (wr*R + wg*G + wb*B + half) >> (16 - grey_bits))`` with
``gmax = 2**grey_bits - 1`` and ``half = 2**(15 - grey_bits)``: 8-bit grey is
``min(255, (... + 128) >> 8)``, 10-bit grey ``min(1023, (... + 32) >> 6)``
(:func:`rtl.spec.params.grey_format`). The weights stay 8-bit, in 1/256.
"""

import numpy as np

from ..spec.params import GREY_WEIGHT_BITS, FixedParams, grey_format

__all__ = ["grey_model", "grey_exact", "grey_units", "check_weights", "check_grey"]

_DEFAULT = FixedParams()


def check_weights(weights):
    """The weights as a tuple of three ints, or ``ValueError``."""
    top = (1 << GREY_WEIGHT_BITS) - 1
    if (not isinstance(weights, (tuple, list)) or len(weights) != 3
            or not all(isinstance(w, (int, np.integer)) and 0 <= int(w) <= top for w in weights)):
        raise ValueError(f"grey weights {weights!r} must be three ints in 0..{top}")
    return tuple(int(w) for w in weights)


def _check_rgb(rgb):
    if not isinstance(rgb, np.ndarray) or rgb.dtype != np.uint8:
        raise TypeError(f"rgb must be a uint8 numpy array, got {type(rgb).__name__} "
                        f"{getattr(rgb, 'dtype', '')}")
    if rgb.ndim < 1 or rgb.shape[-1] != 3:
        raise ValueError(f"rgb shape {rgb.shape} does not end in 3 channels")


def _weighted_sum(rgb, weights):
    """``wr*R + wg*G + wb*B`` exactly (int32: below 2**18)."""
    wr, wg, wb = check_weights(weights)
    _check_rgb(rgb)
    c = rgb.astype(np.int32)
    return wr * c[..., 0] + wg * c[..., 1] + wb * c[..., 2]


def grey_model(rgb, weights=_DEFAULT.grey_weights, grey_bits=_DEFAULT.grey_bits):
    """Grey of an ``(..., 3)`` uint8 RGB array (channel order R, G, B).

    Parameters
    ----------
    rgb : numpy.ndarray of uint8, shape (..., 3)
    weights : tuple of 3 int
        8-bit unsigned, in 1/256; default those of the default
        :class:`FixedParams` (the ``GREY_WEIGHTS`` reset value). Weights
        summing above 256 are legal and saturate.
    grey_bits : int
        8 or 10 (``FixedParams.grey_bits``).

    Returns
    -------
    numpy.ndarray, shape ``rgb.shape[:-1]``
        uint8 for 8-bit grey, uint16 for 10-bit; rounded half up, saturated
        at ``2**grey_bits - 1``.
    """
    g = grey_format(grey_bits)
    s = (_weighted_sum(rgb, weights) + g.half) >> g.shift
    return np.minimum(s, g.max).astype(g.dtype)


def grey_exact(rgb, weights=_DEFAULT.grey_weights):
    """The unrounded grey ``(wr*R + wg*G + wb*B) / 256`` (float64, 8-bit
    units): what :func:`grey_model` rounds, at any ``grey_bits``. Not
    saturated (weights summing to at most 256 keep it in 0..255)."""
    return _weighted_sum(rgb, weights) / float(1 << GREY_WEIGHT_BITS)


def check_grey(grey, grey_bits, name="grey"):
    """Raise unless ``grey`` is a numpy array of ``grey_bits``-bit grey: the
    dtype of :func:`grey_model` (``TypeError``) and no value above
    ``2**grey_bits - 1`` (``ValueError``)."""
    g = grey_format(grey_bits)
    if not isinstance(grey, np.ndarray) or grey.dtype != np.dtype(g.dtype):
        raise TypeError(f"{name} must be a {g.dtype} numpy array ({grey_bits}-bit grey), got "
                        f"{type(grey).__name__} {getattr(grey, 'dtype', '')}")
    if grey.size and int(grey.max()) > g.max:
        raise ValueError(f"{name} holds {int(grey.max())}, above the {grey_bits}-bit grey "
                         f"maximum {g.max}")


def grey_units(grey, grey_bits):
    """float64 grey in 8-bit units, ``grey / 2**(grey_bits - 8)``: the scale
    the log LUT and the float reference work in, whatever the width."""
    check_grey(grey, grey_bits)
    return grey.astype(np.float64) / float(1 << grey_format(grey_bits).unit_shift)
