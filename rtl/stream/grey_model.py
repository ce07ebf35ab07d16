# SPDX-License-Identifier: BSD-2-Clause
"""Bit-exact model of RGB to grey: ``min(255, (wr*R + wg*G + wb*B + 128) >> 8)``."""

import numpy as np

from ..spec.params import FixedParams

__all__ = ["grey_model", "check_weights"]


def check_weights(weights):
    if (not isinstance(weights, (tuple, list)) or len(weights) != 3
            or not all(isinstance(w, (int, np.integer)) and 0 <= int(w) <= 255 for w in weights)):
        raise ValueError(f"grey weights {weights!r} must be three ints in 0..255")
    return tuple(int(w) for w in weights)


def grey_model(rgb, weights=FixedParams().grey_weights):
    """Grey of an ``(..., 3)`` uint8 RGB array (channel order R, G, B).

    ``weights`` default to those of the default :class:`FixedParams` (the
    ``GREY_WEIGHTS`` reset value).

    The weights are 8-bit unsigned, in 1/256; the sum is rounded half up and
    saturated at 255 (weights summing above 256 are legal and saturate).
    """
    wr, wg, wb = check_weights(weights)
    if not isinstance(rgb, np.ndarray) or rgb.dtype != np.uint8:
        raise TypeError(f"rgb must be a uint8 numpy array, got {type(rgb).__name__} "
                        f"{getattr(rgb, 'dtype', '')}")
    if rgb.ndim < 1 or rgb.shape[-1] != 3:
        raise ValueError(f"rgb shape {rgb.shape} does not end in 3 channels")
    c = rgb.astype(np.int32)
    s = (wr * c[..., 0] + wg * c[..., 1] + wb * c[..., 2] + 128) >> 8
    return np.minimum(s, 255).astype(np.uint8)
