# SPDX-License-Identifier: BSD-2-Clause
"""The compiled kernel (``sim.kernel``) against the numpy models it copies.

Every function on seeded random inputs (the seed is attached to a failure
by the ``rng`` fixture) and on extreme ones (full scale, saturating, zero,
most negative), results and flags compared exactly; then the whole tracker,
``FixedTracker(kernel=True)`` against ``FixedTracker(kernel=False)``, step by
step. The kernel must build here: a missing compiler fails these tests.
"""

import os
import pathlib
import subprocess
import sys

import numpy as np
import pytest

from rtl.cmul_model import cmul_model
from rtl.fft.model import fft2d
from rtl.spec.fixed import ROUNDING_MODES, to_object
from rtl.spec.gauss import gauss_table
from rtl.spec.params import FixedParams
from rtl.update_model import divide_model, update_model
from sim import kernel
from sim.model import FixedTracker

ROOT = pathlib.Path(__file__).resolve().parents[1]
P = FixedParams()
I64_MIN, I64_MAX = -(1 << 63), (1 << 63) - 1

#: FFT configurations: sizes, widths, schedules (None: 1 per stage).
FFT_CASES = {
    "default": dict(),
    "8x8-narrow": dict(win_w=8, win_h=8, psr_exclude=5, fft_width=12, twiddle_width=8),
    "16x32-unscaled": dict(win_w=16, win_h=32, psr_exclude=5, fft_width=20, twiddle_width=12,
                           fft_row_scaling=(0, 0, 0, 0), fft_col_scaling=(0, 0, 0, 0, 0)),
    "128x8-mixed": dict(win_w=128, win_h=8, psr_exclude=5, twiddle_width=30,
                        fft_row_scaling=(1, 0, 1, 0, 1, 1, 0), fft_col_scaling=(0, 1, 1)),
    "32x64-24bit": dict(win_w=32, win_h=64, fft_width=24, twiddle_width=16,
                        fft_row_scaling=(1, 1, 0, 1, 1)),
}


@pytest.fixture(scope="module", autouse=True)
def built():
    """Fail (not skip) when the kernel cannot be built."""
    assert kernel.available(), kernel.why_unavailable()


def same(got, want):
    """Exact equality of an int64 kernel result and a model result (int64 or
    object array of Python ints)."""
    np.testing.assert_array_equal(np.asarray(got).astype(object), np.asarray(want, dtype=object))


def check_fft(re, im, p, inverse):
    want = fft2d(re, im, p, inverse=inverse)
    got = kernel.fft2d(re, im, p, inverse=inverse)
    same(got[0], want[0])
    same(got[1], want[1])
    assert got[2] is want[2]
    return want[2]


# -- build and loading ---------------------------------------------------------

def test_library_built_under_build_kernel():
    path = pathlib.Path(kernel.library_path())
    assert path.name == "libmossekernel.so" and path.is_file()
    assert path.parent.parent == ROOT / "build" / "kernel" and kernel.why_unavailable() is None


_PROBE = """
import sys
sys.path.insert(0, {root!r})
import sim.kernel as k
from sim.model import FixedTracker
k.ROOT = __import__("pathlib").Path({tmp!r})
ok = k.available()
print(ok, k.library_path() if ok else k.why_unavailable())
if not ok:
    assert FixedTracker().model_path == "python"
    try:
        FixedTracker(kernel=True)
    except RuntimeError as exc:
        print("raised", exc)
"""


def _probe(tmp, **env):
    code = _PROBE.format(root=str(ROOT), tmp=str(tmp))
    return subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env={**os.environ, **env})


def test_no_compiler_gives_a_reason_not_an_exception(tmp_path):
    p = _probe(tmp_path, CC="/nonexistent/cc")
    out, err = p.communicate(timeout=300)
    assert p.returncode == 0, err
    assert out.startswith("False no C compiler: '/nonexistent/cc'"), out
    assert "raised kernel=True but no C compiler" in out


def test_parallel_builds_share_one_library(tmp_path):
    procs = [_probe(tmp_path) for _ in range(3)]
    outs = [p.communicate(timeout=300) for p in procs]
    assert all(p.returncode == 0 for p in procs), [e for _, e in outs]
    paths = {o.split()[1] for o, _ in outs}
    assert all(o.startswith("True ") for o, _ in outs) and len(paths) == 1, outs
    built_dir = pathlib.Path(paths.pop()).parent
    assert sorted(f.name for f in built_dir.iterdir()) == [".lock", "libmossekernel.so"]


# -- FFT -----------------------------------------------------------------------

@pytest.mark.parametrize("case", sorted(FFT_CASES))
@pytest.mark.parametrize("mode", ROUNDING_MODES)
@pytest.mark.parametrize("inverse", [False, True], ids=["fwd", "inv"])
def test_fft_random(case, mode, inverse, rng):
    p = FixedParams(**FFT_CASES[case], fft_rounding=mode)
    hi = 1 << (p.fft_width - 1)
    shape = (p.win_h, p.win_w)
    flags = set()
    for scale in (hi, hi >> 3, 1 << 10):  # full scale saturates unscaled stages
        re = rng.integers(-scale, scale, shape)
        flags.add(check_fft(re, rng.integers(-scale, scale, shape), p, inverse))
        flags.add(check_fft(re, np.zeros(shape, int), p, inverse))  # the tracker's real input
    if case == "16x32-unscaled":
        assert True in flags  # the flag itself was exercised


@pytest.mark.parametrize("mode", ROUNDING_MODES)
@pytest.mark.parametrize("scaling", [0, 1])
def test_fft_extremes(mode, scaling):
    p = FixedParams(win_w=16, win_h=8, psr_exclude=5, fft_width=16, twiddle_width=12,
                    fft_rounding=mode, fft_row_scaling=(scaling,) * 4,
                    fft_col_scaling=(scaling,) * 3)
    shape = (8, 16)
    lo, hi = -(1 << 15), (1 << 15) - 1
    alt = np.where((np.indices(shape).sum(0) % 2) == 0, hi, lo)
    checker = np.where(np.arange(16) % 4 < 2, lo, hi) * np.ones((8, 1), int)
    cases = [np.zeros(shape, int), np.full(shape, hi), np.full(shape, lo), alt, checker]
    flags = []
    for re in cases:
        for im in (np.zeros(shape, int), np.full(shape, lo), -alt.clip(-hi, hi)):
            for inverse in (False, True):
                flags.append(check_fft(re, im, p, inverse))
    if scaling == 0:
        assert any(flags)


def test_fft_bad_input():
    with pytest.raises(ValueError, match="32-bit signed range"):
        kernel.fft2d(np.full((64, 64), 1 << 31), np.zeros((64, 64), int), P)
    with pytest.raises(ValueError, match="shape"):
        kernel.fft2d(np.zeros((64, 32), int), np.zeros((64, 32), int), P)
    with pytest.raises(TypeError, match="integers"):
        kernel.fft2d(np.zeros((64, 64)), np.zeros((64, 64), int), P)
    with pytest.raises(TypeError, match="FixedParams"):
        kernel.fft2d(np.zeros((64, 64), int), np.zeros((64, 64), int), object())


# -- F * Hc --------------------------------------------------------------------

#: cmul configurations: the third has cmul_shift < 0 (an exact left shift),
#: the fourth cmul_shift == 0.
CMUL_CASES = [dict(), dict(h_frac=62), dict(h_frac=8, gauss_sigma=16.0),
              dict(h_frac=8, gauss_sigma=5.0),
              dict(win_w=16, win_h=32, psr_exclude=5, fft_width=20, h_width=40, h_frac=20)]


@pytest.mark.parametrize("k", range(len(CMUL_CASES)))
@pytest.mark.parametrize("mode", ROUNDING_MODES)
def test_cmul_random(k, mode, rng):
    p = FixedParams(**CMUL_CASES[k], cmul_rounding=mode)
    s = p.cmul_shift
    assert (s < 0, s == 0) == (k == 2, k == 3)
    shape, half = (p.win_h, p.win_w), (p.win_h, p.half_w)
    fmax = 1 << (p.fft_width - 1)
    hmax = (1 << (p.h_width - 1)) - 1
    for fs, hs in ((fmax, hmax), (fmax >> 4, 1 << 30), (1 << 8, min(hmax, 1 << (p.h_frac + 2))),
                   (1 << 4, 8)):
        fr, fi = rng.integers(-fs, fs, shape), rng.integers(-fs, fs, shape)
        hr, hi = rng.integers(-hs, hs + 1, half), rng.integers(-hs, hs + 1, half)
        if hs == 8 and s > 0:  # multiples of 2**(s-1): many exact ties to round
            hr, hi = hr << (s - 1), hi << (s - 1)
        want = cmul_model(fr, fi, to_object(hr), to_object(hi), p)
        got = kernel.cmul(fr, fi, hr, hi, p)
        same(got[0], want[0])
        same(got[1], want[1])
        assert got[2] is want[2]


@pytest.mark.parametrize("mode", ROUNDING_MODES)
def test_cmul_extremes(mode):
    p = P.replace(cmul_rounding=mode)
    shape, half = (64, 64), (64, 33)
    flo, fhi = -(1 << 31), (1 << 31) - 1
    for f in (0, flo, fhi):
        for h in (0, I64_MAX, -I64_MAX, I64_MIN, 1, -1):
            fr = np.full(shape, f)
            fi = np.full(shape, flo if f else 0)
            hr = np.full(half, h)
            hi = np.full(half, -h if h != I64_MIN else I64_MAX)
            want = cmul_model(fr, fi, to_object(hr), to_object(hi), p)
            got = kernel.cmul(fr, fi, hr, hi, p)
            same(got[0], want[0])
            same(got[1], want[1])
            assert got[2] is want[2]


def test_cmul_bad_input():
    with pytest.raises(ValueError, match="shape"):
        kernel.cmul(np.zeros((64, 64), int), np.zeros((64, 64), int), np.zeros((64, 64), int),
                    np.zeros((64, 33), int), P)
    big = np.full((64, 33), 1 << 64, dtype=object)
    with pytest.raises(ValueError, match="outside int64"):
        kernel.cmul(np.zeros((64, 64), int), np.zeros((64, 64), int), big, big, P)
    with pytest.raises(ValueError, match="62 bits"):
        kernel.cmul(np.full((64, 64), 1 << 62), np.zeros((64, 64), int),
                    np.zeros((64, 33), int), np.zeros((64, 33), int), P)


# -- update and division -------------------------------------------------------

UPDATE_CASES = [dict(), dict(eta_shift=1),
                dict(eta_shift=8, coef_width=48, coef_frac=47, fft_width=28, gauss_frac=20),
                dict(fft_width=20, coef_width=32, coef_frac=24, gauss_frac=12, h_width=32,
                     h_frac=16)]


def check_update(a_re, a_im, b, fr, fi, g, p):
    want = update_model(to_object(a_re), to_object(a_im), to_object(b), fr, fi, g, p)
    got = kernel.update(a_re, a_im, b, fr, fi, g, p)
    for x, y in zip(got[:3], want[:3]):
        same(x, y)
    assert got[3] is want[3]
    return want[3]


@pytest.mark.parametrize("k", range(len(UPDATE_CASES)))
def test_update_random(k, rng):
    p = FixedParams(**UPDATE_CASES[k])
    shape = (p.win_h, p.half_w)
    cmax = 1 << (p.coef_width - 1)
    fmax = 1 << (p.fft_width - 1)
    g = gauss_table(p)
    sats = []
    for cs, fs in ((cmax, fmax), (cmax >> 8, 1 << (p.fft_frac - 1)), (1 << 20, 1 << 6)):
        a_re, a_im = rng.integers(-cs, cs, shape), rng.integers(-cs, cs, shape)
        b = rng.integers(-cs, cs, shape)
        fr, fi = rng.integers(-fs, fs, shape), rng.integers(-fs, fs, shape)
        sats.append(check_update(a_re, a_im, b, fr, fi, g, p))
    assert sats[0]  # full-scale spectra saturate


def test_update_extremes():
    p = P
    g_max = np.full((4, 4), (1 << p.gauss_frac) - 1)
    lo, hi = -(1 << 31), (1 << 31) - 1
    for a in (0, I64_MAX, I64_MIN, -1):
        for f in (0, lo, hi):
            for g in (g_max, np.zeros((4, 4), int), np.full((4, 4), 1 << 40)):
                arr = np.full((4, 4), a)
                check_update(arr, -arr - 1, arr, np.full((4, 4), f), np.full((4, 4), lo), g, p)


def test_update_range_guard():
    z = np.zeros((2, 2), int)
    with pytest.raises(ValueError, match="exact range"):
        kernel.update(z, z, z, np.full((2, 2), 1 << 62), z, np.full((2, 2), 1 << 62), P)


DIVIDE_CASES = [dict(), dict(reg=0.0), dict(h_width=32, h_frac=8), dict(h_frac=62, reg=0.5)]


@pytest.mark.parametrize("k", range(len(DIVIDE_CASES)))
def test_divide_random(k, rng):
    p = FixedParams(**DIVIDE_CASES[k])
    shape = (p.win_h, p.half_w)
    for s in (1 << 63, 1 << 40, 1 << 8):
        a_re, a_im = rng.integers(-s, s, shape, dtype=np.int64), rng.integers(-s, s, shape)
        b = rng.integers(-(s >> 4), s, shape)
        want = divide_model(to_object(a_re), to_object(a_im), to_object(b), p)
        got = kernel.divide(a_re, a_im, b, p)
        same(got[0], want[0])
        same(got[1], want[1])
        assert got[2] is want[2]


def test_divide_extremes():
    vals = [0, 1, -1, I64_MAX, I64_MIN, 1 << 40, -(1 << 40)]
    a = np.array([[x for x in vals for _ in vals]])
    b = np.array([[y for _ in vals for y in vals]])
    for p in (P, P.replace(reg=0.0), P.replace(h_width=33, h_frac=32)):
        for bb in (b, -b, b - p.reg_q, np.full_like(b, -p.reg_q)):
            want = divide_model(to_object(a), to_object(a[:, ::-1]), to_object(bb), p)
            got = kernel.divide(a, a[:, ::-1], bb, p)
            same(got[0], want[0])
            same(got[1], want[1])
            assert got[2] is want[2]


# -- the whole tracker ---------------------------------------------------------

def random_walk(rng, n, size=(200, 240)):
    """A textured frame with a bright textured patch on a random walk."""
    h, w = size
    base = rng.integers(0, 120, (h, w, 3)).astype(np.uint8)
    patch = rng.integers(120, 256, (24, 30, 3)).astype(np.uint8)
    pos = np.array([w // 2, h // 2], dtype=float)
    frames, boxes = [], []
    for _ in range(n):
        f = base.copy()
        x, y = int(pos[0]), int(pos[1])
        f[y - 12:y + 12, x - 15:x + 15] = patch
        frames.append(f)
        boxes.append((x - 15, y - 12, 30, 24))
        pos = np.clip(pos + rng.normal(0, 2.5, 2), 40, [w - 40, h - 40])
    return frames, boxes[0]


def run_pair(frames, box, params=None, **kw):
    """Step both paths over ``frames`` and compare everything at every step."""
    tk = FixedTracker(params, kernel=True, **kw).init(frames[0], box)
    tp = FixedTracker(params, kernel=False, **kw).init(frames[0], box)
    assert (tk.model_path, tp.model_path) == ("kernel", "python")
    updates = []
    for k, f in enumerate(frames[1:], 1):
        a, b = tk.step(f), tp.step(f)
        got = (a.cx, a.cy, a.dx, a.dy, a.peak, a.psr, a.updated)
        assert got == (b.cx, b.cy, b.dx, b.dy, b.peak, b.psr, b.updated), k
        np.testing.assert_array_equal(a.response, b.response)
        for name in ("a_re", "a_im", "b", "h_re", "h_im"):
            kv, pv = getattr(tk, name), getattr(tp, name)
            assert kv.dtype == object and pv.dtype == object
            np.testing.assert_array_equal(kv, pv, err_msg=f"{name} at step {k}")
        assert tk.flags == tp.flags, k
        updates.append(a.updated)
    return tk, updates


def test_tracker_equivalence_scene():
    from sim.scenes import get_scene
    scene = get_scene("reef_haze", width=320, height=240, frames=21)
    frames = [scene.frame(k) for k in range(21)]
    tk, updates = run_pair(frames, scene.box(0))
    assert all(updates)


def test_tracker_equivalence_10bit_grey(rng):
    """The kernel starts after the grey and the LUT: a 10-bit grey tracker
    runs the same on both paths (and differs from the 8-bit one)."""
    frames, box = random_walk(rng, 11)
    p = FixedParams(grey_bits=10)
    tk, updates = run_pair(frames, box, p)
    assert all(updates)
    b8 = FixedTracker(kernel=True).init(frames[0], box).b
    b10 = FixedTracker(p, kernel=True).init(frames[0], box).b
    assert any(int(x) != int(y) for x, y in zip(b8.flat, b10.flat))


def test_tracker_equivalence_random_walk_with_gate_and_saturation(rng):
    frames, box = random_walk(rng, 21)
    # narrow words so that the FFT, F*Hc and the coefficients saturate, and
    # a PSR gate so that some steps skip the update
    p = FixedParams(win_w=32, win_h=32, fft_width=16, twiddle_width=10, fft_rounding="trunc",
                    fft_row_scaling=(0, 1, 0, 1, 1), coef_width=32, coef_frac=24,
                    gauss_frac=12, h_width=32, h_frac=20, cmul_rounding="convergent")
    tk, updates = run_pair(frames, box, p, psr_threshold=6.0)
    assert tk.flags.fft_overflow and tk.flags.cmul_overflow
    assert 0 < sum(updates) < len(updates)  # the gate both passed and blocked


def test_tracker_path_choice():
    assert FixedTracker().model_path == "kernel"
    assert FixedTracker(kernel=False).model_path == "python"
    with pytest.raises(TypeError, match="kernel"):
        FixedTracker(kernel="yes")


def test_tracker_coefficients_roundtrip():
    t = FixedTracker(P.replace(win_w=16, win_h=16, psr_exclude=5), kernel=True)
    shape = (16, 9)
    ones = np.full(shape, 1 << 60, dtype=object)
    t.load_coefficients(ones, -ones, ones)
    assert t.a_re.dtype == object and t.a_re[0, 0] == 1 << 60 and t.a_im[0, 0] == -(1 << 60)
    assert type(t.h_re[0, 0]) is int
    with pytest.raises(ValueError, match="outside int64"):
        t.load_coefficients(ones * 16, ones, ones)
