# SPDX-License-Identifier: BSD-2-Clause
"""Word layout of the two PS-facing BRAMs (documented in ``docs/bram_layout.md``).

Coefficient BRAM ("H FROM PS")
------------------------------
Entry ``k = v * (W/2 + 1) + u`` of the Hermitian half plane
(``u = 0 .. W/2``, ``v = 0 .. H-1``) occupies 64 bytes::

    byte address = 64*k + 8*part + 4*half

``part``: 0 = A real, 1 = A imaginary, 2 = B, 4 = Hc real, 5 = Hc imaginary
(parts 4 and 5 are read-only, derived by the PL); 3, 6 and 7 read as zero.
Each part is a 64-bit two's-complement value; ``half`` 0 is bits [31:0] and
``half`` 1 bits [63:32], so a little-endian 64-bit store of the value lands
it correctly.

Patch BRAM ("PATCH TO PS")
--------------------------
The ``patch_h x patch_w`` grey patch, row-major, pixel ``k = y * patch_w + x``
in ``B = params.grey.bytes`` little-endian bytes at byte address ``B * k``:

* 8-bit grey: one byte a pixel, four pixels a 32-bit word (pixel ``4i`` in
  bits [7:0] of word ``i``);
* 10-bit grey: a 16-bit little-endian half a pixel (bits 15:10 zero), two
  pixels a word (pixel ``2i`` in bits [15:0] of word ``i``), so the PS reads
  the patch as a ``uint16_t`` array with no unpacking.

Read-only from the PS. :func:`patch_word_count` and :func:`patch_aperture`
derive the size from the parameters.
"""

import numpy as np

__all__ = ["PART_A_RE", "PART_A_IM", "PART_B", "PART_H_RE", "PART_H_IM", "WRITABLE_PARTS",
           "coef_address", "coef_aperture", "coef_words", "coef_from_words", "patch_aperture",
           "patch_pixels_per_word", "patch_word_count", "patch_words", "patch_from_words",
           "ENTRY_BYTES", "WORD_BYTES"]

PART_A_RE, PART_A_IM, PART_B, PART_H_RE, PART_H_IM = 0, 1, 2, 4, 5
WRITABLE_PARTS = (PART_A_RE, PART_A_IM, PART_B)
ENTRY_BYTES = 64
#: Bytes of a BRAM word (both PS ports are 32-bit).
WORD_BYTES = 4
_MASK32 = (1 << 32) - 1


def _pow2_at_least(n):
    return 1 << max(0, (int(n) - 1).bit_length())


def coef_address(u, v, part, half, params):
    """Byte address of one 32-bit word of the coefficient BRAM."""
    if not 0 <= u <= params.win_w // 2:
        raise ValueError(f"u={u} outside the half plane 0..{params.win_w // 2}")
    if not 0 <= v < params.win_h:
        raise ValueError(f"v={v} outside 0..{params.win_h - 1}")
    if part not in (0, 1, 2, 3, 4, 5, 6, 7):
        raise ValueError(f"part={part} is not 0..7")
    if half not in (0, 1):
        raise ValueError(f"half={half} is not 0 or 1")
    k = v * params.half_w + u
    return ENTRY_BYTES * k + 8 * part + 4 * half


def coef_aperture(params):
    """Size in bytes of the coefficient BRAM's address range (a power of two)."""
    return _pow2_at_least(params.n_coef * ENTRY_BYTES)


def patch_pixels_per_word(params):
    """Patch pixels in a 32-bit word: 4 for 8-bit grey, 2 for 10-bit."""
    return WORD_BYTES // params.grey.bytes


def patch_word_count(params):
    """32-bit words the patch fills."""
    ppw = patch_pixels_per_word(params)
    return (params.patch_w * params.patch_h + ppw - 1) // ppw


def patch_aperture(params):
    """Size in bytes of the patch BRAM's address range (a power of two)."""
    return _pow2_at_least(WORD_BYTES * patch_word_count(params))


def _split64(v):
    v = int(v) & ((1 << 64) - 1)
    return v & _MASK32, v >> 32


def coef_words(a_re, a_im, b, params):
    """``[(byte_address, word), ...]`` writing A and B, in address order."""
    for arr in (a_re, a_im, b):
        if np.shape(arr) != (params.win_h, params.half_w):
            raise ValueError(f"coefficient array shape {np.shape(arr)} is not "
                             f"({params.win_h}, {params.half_w})")
    lo, hi = -(1 << 63), (1 << 63) - 1
    out = []
    for v in range(params.win_h):
        for u in range(params.half_w):
            for part, arr in ((PART_A_RE, a_re), (PART_A_IM, a_im), (PART_B, b)):
                val = int(arr[v, u])
                if not lo <= val <= hi:
                    raise ValueError(f"coefficient {val} at (u={u}, v={v}) exceeds 64 bits")
                w0, w1 = _split64(val)
                base = coef_address(u, v, part, 0, params)
                out.append((base, w0))
                out.append((base + 4, w1))
    return out


def coef_from_words(read32, params, parts=(PART_A_RE, PART_A_IM, PART_B, PART_H_RE, PART_H_IM)):
    """Read parts back through ``read32(byte_address) -> int``.

    Returns
    -------
    dict part -> object array (win_h, win_w/2 + 1) of signed Python ints
    """
    out = {}
    for part in parts:
        arr = np.empty((params.win_h, params.half_w), dtype=object)
        for v in range(params.win_h):
            for u in range(params.half_w):
                base = coef_address(u, v, part, 0, params)
                val = (read32(base) & _MASK32) | ((read32(base + 4) & _MASK32) << 32)
                arr[v, u] = val - (1 << 64) if val >> 63 else val
        out[part] = arr
    return out


def _pixel_dtype(nbytes):
    """The little-endian numpy dtype of a patch pixel of ``nbytes``."""
    return np.dtype(f"<u{nbytes}")


def patch_words(patch, params=None):
    """``[(byte_address, word), ...]`` holding a patch (the PL's side).

    Parameters
    ----------
    patch : numpy.ndarray
        The grey patch: uint8 (8-bit grey, four pixels a word) or uint16
        (10-bit grey, two a word).
    params : FixedParams or None
        When given, the patch must be of its grey dtype, hold no value above
        its grey maximum and have its ``(patch_h, patch_w)`` shape
        (``TypeError`` / ``ValueError``); without, the layout follows the
        dtype.
    """
    if not isinstance(patch, np.ndarray) or patch.dtype not in (np.uint8, np.uint16):
        raise TypeError(f"patch must be a uint8 or uint16 numpy array, got "
                        f"{type(patch).__name__} {getattr(patch, 'dtype', '')}")
    if params is not None:
        g = params.grey
        if patch.dtype != np.dtype(g.dtype):
            raise TypeError(f"patch dtype {patch.dtype} is not the {g.dtype} of "
                            f"grey_bits={g.bits}")
        if patch.shape != (params.patch_h, params.patch_w):
            raise ValueError(f"patch shape {patch.shape} is not "
                             f"({params.patch_h}, {params.patch_w})")
        if patch.size and int(patch.max()) > g.max:
            raise ValueError(f"patch holds {int(patch.max())}, above the grey maximum {g.max}")
    nbytes = patch.dtype.itemsize
    flat = patch.reshape(-1).astype(_pixel_dtype(nbytes))
    pad = (-flat.size) % (WORD_BYTES // nbytes)
    flat = np.concatenate([flat, np.zeros(pad, dtype=flat.dtype)])
    words = flat.view("<u4")
    return [(WORD_BYTES * i, int(w)) for i, w in enumerate(words)]


def patch_from_words(read32, params):
    """Read the patch through ``read32``; returns ``(patch_h, patch_w)`` of
    the grey dtype (uint8 for 8-bit grey, uint16 for 10-bit)."""
    g = params.grey
    n = params.patch_w * params.patch_h
    words = np.array([read32(WORD_BYTES * i) & _MASK32 for i in range(patch_word_count(params))],
                     dtype="<u4")
    pix = words.view(_pixel_dtype(g.bytes))[:n]
    return pix.astype(g.dtype).reshape(params.patch_h, params.patch_w)
