# SPDX-License-Identifier: BSD-2-Clause
"""A compiled, bit-exact copy of the system model's hot path.

``mosse_kernel.c`` implements, operation by operation, four of the numpy
models, which remain the specification:

=================  ===========================================
:func:`fft2d`      ``rtl.fft.model.fft2d`` (forward and inverse)
:func:`cmul`       ``rtl.cmul_model.cmul_model``
:func:`update`     ``rtl.update_model.update_model``
:func:`divide`     ``rtl.update_model.divide_model``
=================  ===========================================

Each function takes the model's arguments and returns the model's results
and flags, but as ``int64`` arrays where the model returns object arrays of
Python ints (A, B and Hc fit in 64 bits for every :class:`FixedParams`).
Inputs outside the ranges for which the C code is provably exact raise
``ValueError`` instead of giving a different answer.

The C source is compiled on first use with ``$CC`` (default ``cc``) into
``build/kernel/<hash>/libmossekernel.so`` under the repository root, the hash
covering the source, the compiler command and the flags; a file lock keeps
parallel test workers from building it twice. Nothing happens at import:
:func:`available` tries the build once and :func:`why_unavailable` says why
it failed (no compiler, compile error, unwritable directory, ...).
"""

import ctypes
import functools
import hashlib
import os
import pathlib
import shlex
import shutil
import subprocess
import tempfile
import threading

import numpy as np

from rtl.fft.model import twiddle_table
from rtl.spec.fixed import ROUNDING_MODES
from rtl.spec.params import FixedParams, ilog2

__all__ = ["available", "why_unavailable", "library_path", "fft2d", "cmul", "update",
           "divide", "as_int64"]

SOURCE = pathlib.Path(__file__).with_name("mosse_kernel.c")
ROOT = pathlib.Path(__file__).resolve().parents[2]
LIB_NAME = "libmossekernel.so"
CFLAGS = ("-O2", "-shared", "-fPIC", "-std=gnu11")
ABI = 3  # mk_abi() of the matching source

_P = ctypes.c_void_p
_I = ctypes.c_int
_L = ctypes.c_long
_Q = ctypes.c_int64
_SIGNATURES = {
    "mk_abi": (_I, []),
    "mk_fft2d": (_I, [_I, _I, _P, _P, _P, _P, _P, _P, _P, _P, _P, _P, _I, _I, _I, _I, _P]),
    "mk_cmul": (_I, [_I, _I, _P, _P, _P, _P, _P, _P, _I, _I, _I]),
    "mk_update": (_I, [_L, _P, _P, _P, _P, _P, _P, _P, _P, _P, _I, _I, _I, _I]),
    "mk_divide": (_I, [_L, _P, _P, _P, _P, _P, _Q, _I, _I]),
}

_state = {"tried": False, "lib": None, "why": None, "path": None}
_state_lock = threading.Lock()


class _BuildError(Exception):
    pass


# -- building and loading -----------------------------------------------------

def _compiler():
    return shlex.split(os.environ.get("CC", "")) or ["cc"]


def _build_key(cc):
    h = hashlib.sha256(SOURCE.read_bytes())
    h.update("\0".join([*cc, *CFLAGS]).encode())
    return h.hexdigest()[:16]


def _build_root():
    """``build/kernel`` under the repository, or a temporary directory if that
    cannot be written (an installed, read-only tree)."""
    for base in (ROOT / "build" / "kernel",
                 pathlib.Path(tempfile.gettempdir()) / "mosse4k-kernel"):
        try:
            base.mkdir(parents=True, exist_ok=True)
        except OSError:
            continue
        if os.access(base, os.W_OK):
            return base
    raise _BuildError("no writable build directory (build/kernel or the temporary directory)")


@functools.lru_cache(maxsize=None)
def _flock_module():
    try:
        import fcntl
        return fcntl
    except ImportError:  # not POSIX: the atomic rename alone must do
        return None


def _compile(cc, out):
    """Compile into ``out`` via a private temporary name, then rename: a
    reader never sees a half-written library."""
    tmp = out.with_name(f"{out.name}.{os.getpid()}.tmp")
    cmd = [*cc, *CFLAGS, "-o", str(tmp), str(SOURCE)]
    try:
        r = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    except (OSError, subprocess.SubprocessError) as exc:
        raise _BuildError(f"{shlex.join(cmd)} failed to run: {exc}") from None
    if r.returncode != 0:
        tmp.unlink(missing_ok=True)
        msg = (r.stderr or r.stdout).strip().splitlines()
        raise _BuildError(f"{shlex.join(cmd)} exited {r.returncode}: "
                          + (" | ".join(msg[:5]) or "no output"))
    os.replace(tmp, out)


def _build():
    """Path of the compiled library, building it if needed (under a lock)."""
    if not SOURCE.is_file():
        raise _BuildError(f"kernel source {SOURCE} is missing")
    cc = _compiler()
    if shutil.which(cc[0]) is None:
        raise _BuildError(f"no C compiler: {cc[0]!r} not found on PATH (set CC)")
    d = _build_root() / _build_key(cc)
    d.mkdir(parents=True, exist_ok=True)
    out = d / LIB_NAME
    if out.is_file():
        return out
    fcntl = _flock_module()
    with open(d / ".lock", "w") as lk:
        if fcntl is not None:
            fcntl.flock(lk, fcntl.LOCK_EX)  # released when the file closes
        if not out.is_file():  # another process may have built it meanwhile
            _compile(cc, out)
    return out


def _load():
    path = _build()
    try:
        lib = ctypes.CDLL(str(path))
    except OSError as exc:
        raise _BuildError(f"cannot load {path}: {exc}") from None
    for name, (res, args) in _SIGNATURES.items():
        fn = getattr(lib, name)
        fn.restype, fn.argtypes = res, args
    if lib.mk_abi() != ABI:
        raise _BuildError(f"{path} has ABI {lib.mk_abi()}, expected {ABI}")
    return lib, path


def _ensure():
    with _state_lock:
        if not _state["tried"]:
            _state["tried"] = True
            try:
                _state["lib"], _state["path"] = _load()
            except _BuildError as exc:
                _state["why"] = str(exc)
            except OSError as exc:  # a file-system surprise while building
                _state["why"] = f"{type(exc).__name__}: {exc}"
    return _state["lib"]


def available():
    """Whether the compiled kernel can be used (builds it on the first call)."""
    return _ensure() is not None


def why_unavailable():
    """Why :func:`available` is False (one line), or None when it is True."""
    _ensure()
    return _state["why"]


def library_path():
    """The loaded shared library's path, or None."""
    _ensure()
    return _state["path"]


def _lib():
    lib = _ensure()
    if lib is None:
        raise RuntimeError(f"the compiled kernel is unavailable: {_state['why']}")
    return lib


# -- argument conversion ------------------------------------------------------

def _ptr(a):
    return a.ctypes.data


def as_int64(x, name="array"):
    """``x`` as a C-contiguous int64 array, exactly.

    Parameters
    ----------
    x : array_like of int
        Integer dtype, or object dtype holding Python/numpy ints.
    name : str
        Used in error messages.

    Raises
    ------
    TypeError
        If ``x`` does not hold integers.
    ValueError
        If a value does not fit in int64.
    """
    a = np.asarray(x)
    if a.dtype == object:
        vals = a.ravel().tolist()
        types = set(map(type, vals))
        if not all(issubclass(t, (int, np.integer)) and t is not bool for t in types):
            raise TypeError(f"{name} must hold integers")
        if vals and (min(vals) < -(1 << 63) or max(vals) >= 1 << 63):
            raise ValueError(f"{name} holds a value outside int64, which the kernel cannot hold")
        return np.array(vals, dtype=np.int64).reshape(a.shape)
    if a.dtype.kind not in "iu":
        raise TypeError(f"{name} must hold integers, not {a.dtype}")
    if a.dtype == np.uint64 and a.size and a.max() >= 1 << 63:
        raise ValueError(f"{name} holds a value outside int64, which the kernel cannot hold")
    return np.ascontiguousarray(a, dtype=np.int64)


def _shaped(x, name, shape):
    a = as_int64(x, name)
    if a.shape != shape:
        raise ValueError(f"{name} has shape {a.shape}, expected {shape}")
    return a


def _mag_bits(*arrays):
    """Smallest ``b`` with ``|v| < 2**b`` for every value (0 for all-zero)."""
    m = 0
    for a in arrays:
        if a.size:
            m = max(m, -int(a.min()), int(a.max()))
    return m.bit_length()


def _check_params(params):
    if not isinstance(params, FixedParams):
        raise TypeError(f"params must be FixedParams, got {type(params).__name__}")


# -- the four functions -------------------------------------------------------

@functools.lru_cache(maxsize=64)
def _fft_consts(params):
    """Per-parameter-set constants: twiddles from the model's own
    ``twiddle_table`` (so both round cos/sin the same way) and schedules."""
    def tables(n):
        c, d = twiddle_table(n, params.twiddle_width)
        return np.ascontiguousarray(c, np.int64), np.ascontiguousarray(d, np.int64)
    sr = np.array([int(s) for s in params.row_scaling], dtype=np.intc)
    sc = np.array([int(s) for s in params.col_scaling], dtype=np.intc)
    if len(sr) != ilog2(params.win_w) or len(sc) != ilog2(params.win_h):
        raise ValueError("row/column scaling does not have one shift per butterfly stage")
    cw, dw = tables(params.win_w)
    ch, dh = tables(params.win_h)
    keep = (cw, dw, sr, ch, dh, sc)  # the cache holds the arrays behind the addresses
    return keep, tuple(map(_ptr, keep)), ROUNDING_MODES.index(params.fft_rounding)


def fft2d(re, im, params, inverse=False):
    """Compiled ``rtl.fft.model.fft2d``: the same arguments and results.

    Parameters
    ----------
    re, im : array_like of int, shape (win_h, win_w)
        Each value within ``params.fft_width`` signed bits.
    params : FixedParams
    inverse : bool

    Returns
    -------
    re, im : int64 arrays (win_h, win_w), natural order
    overflow : bool
        Whether any stage saturated.
    """
    _check_params(params)
    lib = _lib()
    shape = (params.win_h, params.win_w)
    re = _shaped(re, "re", shape)
    im = _shaped(im, "im", shape)
    _, consts, mode = _fft_consts(params)
    ore = np.empty(shape, np.int64)
    oim = np.empty(shape, np.int64)
    scratch = np.empty(2 * ore.size, np.int64)
    r = lib.mk_fft2d(shape[0], shape[1], _ptr(re), _ptr(im), _ptr(ore), _ptr(oim), *consts,
                     params.fft_width, params.twiddle_width, mode, int(bool(inverse)),
                     _ptr(scratch))
    if r == -1:
        raise ValueError(f"input exceeds {params.fft_width}-bit signed range")
    if r < 0:
        raise ValueError(f"window {shape} is not supported by the kernel")
    return ore, oim, bool(r)


def cmul(fr, fi, hr_half, hi_half, params):
    """Compiled ``rtl.cmul_model.cmul_model``.

    Parameters
    ----------
    fr, fi : array_like of int, shape (win_h, win_w)
        Window spectrum; ``|value| < 2**62`` (the FFT gives at most 32 bits).
    hr_half, hi_half : array_like of int, shape (win_h, win_w/2 + 1)
        Stored filter, within int64.
    params : FixedParams

    Returns
    -------
    pr, pi : int64 arrays (win_h, win_w)
    overflow : bool
    """
    _check_params(params)
    lib = _lib()
    shape = (params.win_h, params.win_w)
    half = (params.win_h, params.half_w)
    fr, fi = _shaped(fr, "fr", shape), _shaped(fi, "fi", shape)
    hr, hi = _shaped(hr_half, "hr_half", half), _shaped(hi_half, "hi_half", half)
    # |F| < 2**62 and |Hc| <= 2**63 keep a*c - b*d below 2**127.
    if _mag_bits(fr, fi) > 62:
        raise ValueError("fr/fi exceed 62 bits, outside the kernel's exact range")
    s = params.cmul_shift
    pr = np.empty(shape, np.int64)
    pi = np.empty(shape, np.int64)
    over = lib.mk_cmul(shape[0], shape[1], _ptr(fr), _ptr(fi), _ptr(hr), _ptr(hi),
                       _ptr(pr), _ptr(pi), s, ROUNDING_MODES.index(params.cmul_rounding),
                       params.fft_width)
    return pr, pi, bool(over)


def update(a_re, a_im, b, fr, fi, g, params):
    """Compiled ``rtl.update_model.update_model`` (any common shape).

    Parameters
    ----------
    a_re, a_im, b : array_like of int within int64
    fr, fi, g : array_like of int
        The new window's half-plane spectrum and the Gaussian spectrum.
    params : FixedParams

    Returns
    -------
    a_re, a_im, b : int64 arrays
    overflow : bool
        Whether any result saturated to ``coef_width`` bits.
    """
    _check_params(params)
    lib = _lib()
    a_re = as_int64(a_re, "a_re")
    shape = a_re.shape
    a_im, b = _shaped(a_im, "a_im", shape), _shaped(b, "b", shape)
    fr, fi, g = (_shaped(v, n, shape) for v, n in ((fr, "fr"), (fi, "fi"), (g, "g")))
    sa = params.coef_frac - params.gauss_frac - params.fft_frac
    sb = params.coef_frac - 2 * params.fft_frac
    bf, bg = _mag_bits(fr, fi), _mag_bits(g)
    # TA, TB and X - (X >> e) + (T >> e) must stay inside 127 bits.
    if bg + bf + sa > 124 or 2 * bf + 1 + sb > 124:
        raise ValueError(f"update inputs of {bf} (F) and {bg} (G) bits are outside the "
                         f"kernel's exact range")
    out = [np.empty(shape, np.int64) for _ in range(3)]
    over = lib.mk_update(a_re.size, _ptr(a_re), _ptr(a_im), _ptr(b), _ptr(fr), _ptr(fi),
                         _ptr(g), *map(_ptr, out), sa, sb, params.eta_shift,
                         params.coef_width)
    return out[0], out[1], out[2], bool(over)


def divide(a_re, a_im, b, params):
    """Compiled ``rtl.update_model.divide_model`` (any common shape).

    Returns
    -------
    hr, hi : int64 arrays
    div0 : bool
        Whether any denominator ``B + reg_q`` was <= 0 (those entries are 0).
    """
    _check_params(params)
    lib = _lib()
    a_re = as_int64(a_re, "a_re")
    shape = a_re.shape
    a_im, b = _shaped(a_im, "a_im", shape), _shaped(b, "b", shape)
    reg = params.reg_q
    if not 0 <= reg < 1 << 63:
        raise ValueError(f"reg_q={reg} does not fit in int64")
    hr = np.empty(shape, np.int64)
    hi = np.empty(shape, np.int64)
    div0 = lib.mk_divide(a_re.size, _ptr(a_re), _ptr(a_im), _ptr(b), _ptr(hr), _ptr(hi),
                         reg, params.h_frac, params.h_width)
    return hr, hi, bool(div0)
