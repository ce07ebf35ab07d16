# SPDX-License-Identifier: BSD-2-Clause
"""The FFT model against numpy, against an independent scalar rendering of
the same R2^2 structure, and on its exactly predictable inputs."""

import numpy as np
import pytest

from rtl.spec.fixed import round_shift
from rtl.fft.model import bitrev, fft1d, fft2d, stage_plan, twiddle_table
from rtl.spec.params import FixedParams


def scalar_r22(x, n, width, tw, scaling, mode, inverse):
    """Recursive scalar R2^2 DIF, written from the decomposition
    k = k1 + 2 k2 + 4 k3, n = N/2 n1 + N/4 n2 + n3, with the model's rounding.
    Returns the output in bit-reversed order (as the in-place positions)."""
    lo, hi = -(1 << (width - 1)), (1 << (width - 1)) - 1
    sat = lambda v: min(max(v, lo), hi)
    rnd = lambda v, s: sat(round_shift(v, s, mode))
    c_all, d_all = twiddle_table(n, tw)
    if inverse:
        d_all = -d_all
    tf = tw - 2

    def rec(block, m, stage):
        # block: list of (re, im) of length m, in in-place order
        if m == 1:
            return block
        if m == 2:
            s = scaling[stage]
            (ar, ai), (br, bi) = block
            return [(rnd(ar + br, s), rnd(ai + bi, s)), (rnd(ar - br, s), rnd(ai - bi, s))]
        s1, s2 = scaling[stage], scaling[stage + 1]
        h, q = m // 2, m // 4
        b = [None] * m
        for p in range(h):
            (ar, ai), (br, bi) = block[p], block[p + h]
            b[p] = (rnd(ar + br, s1), rnd(ai + bi, s1))
            b[p + h] = (rnd(ar - br, s1), rnd(ai - bi, s1))
        out = [None] * m
        for k1 in range(2):
            for n3 in range(q):
                ur, ui = b[k1 * h + n3]
                vr, vi = b[k1 * h + q + n3]
                if k1 == 1:  # multiply v by -j (inverse +j)
                    vr, vi = (vi, -vr) if not inverse else (-vi, vr)
                out[k1 * h + n3] = (rnd(ur + vr, s2), rnd(ui + vi, s2))
                out[k1 * h + q + n3] = (rnd(ur - vr, s2), rnd(ui - vi, s2))
        if m > 4:
            for k1 in range(2):
                for k2 in range(2):
                    for n3 in range(q):
                        pos = k1 * h + k2 * q + n3
                        e = (n3 * (k1 + 2 * k2)) % m
                        c, d = int(c_all[e * n // m]), int(d_all[e * n // m])
                        xr, xi = out[pos]
                        out[pos] = (rnd(xr * c - xi * d, tf), rnd(xr * d + xi * c, tf))
        res = []
        for j in range(4):
            res += rec(out[j * q:(j + 1) * q], q, stage + 2)
        return res

    return rec(list(x), n, 0)


@pytest.mark.parametrize("n", [4, 8, 16, 32, 64, 128])
@pytest.mark.parametrize("inverse", [False, True])
@pytest.mark.parametrize("mode", ["trunc", "half_up", "convergent"])
def test_matches_independent_scalar_structure(n, inverse, mode, rng):
    width, tw = 24, 18
    scaling = tuple(int(v) for v in rng.integers(0, 2, n.bit_length() - 1))
    re = rng.integers(-2**(width - 3), 2**(width - 3), (3, n))
    im = rng.integers(-2**(width - 3), 2**(width - 3), (3, n))
    x, y, _ = fft1d(re, im, n, width=width, twiddle_width=tw, scaling=scaling, rounding=mode,
                    inverse=inverse)
    for row in range(3):
        ref = scalar_r22(zip(re[row].tolist(), im[row].tolist()), n, width, tw, scaling, mode,
                         inverse)
        assert [(int(a), int(b)) for a, b in zip(x[row], y[row])] == ref


@pytest.mark.parametrize("n", [8, 64, 256, 1024])
def test_accuracy_against_numpy(n, rng):
    re = rng.integers(-2**29, 2**29, (4, n))
    im = rng.integers(-2**29, 2**29, (4, n))
    for inverse in (False, True):
        x, y, over = fft1d(re, im, n, width=32, twiddle_width=25, scaling=(1,) * (n.bit_length() - 1),
                           rounding="half_up", inverse=inverse)
        assert not over
        z = (x + 1j * y)[:, bitrev(n)]
        ref = np.fft.ifft(re + 1j * im, axis=1) if inverse else np.fft.fft(re + 1j * im, axis=1) / n
        sqnr = 10 * np.log10(np.sum(np.abs(ref) ** 2) / np.sum(np.abs(z - ref) ** 2))
        assert sqnr > 130, (n, inverse, sqnr)


def test_exact_cases():
    n, w = 64, 32
    kw = dict(width=w, twiddle_width=18, scaling=(1,) * 6, rounding="half_up")
    br = bitrev(n)
    # impulse at 0 -> flat spectrum a/N, exactly
    re = np.zeros((1, n), dtype=np.int64); re[0, 0] = 64 * 12345
    x, y, _ = fft1d(re, np.zeros_like(re), n, **kw)
    assert np.all(x == 12345) and np.all(y == 0)
    # DC -> only bin 0, exactly
    re = np.full((1, n), -7777, dtype=np.int64)
    x, y, _ = fft1d(re, np.zeros_like(re), n, **kw)
    nat = x[0, br]
    assert nat[0] == -7777 and np.all(nat[1:] == 0) and np.all(y == 0)
    # alternating sign -> only bin N/2
    re = np.array([[5000 * (-1) ** k for k in range(n)]], dtype=np.int64)
    x, y, _ = fft1d(re, np.zeros_like(re), n, **kw)
    nat = x[0, br]
    assert nat[n // 2] == 5000 and np.count_nonzero(nat) == 1
    # full-scale negative DC: no overflow at 1/2 per stage
    re = np.full((1, n), -(1 << (w - 1)), dtype=np.int64)
    x, y, over = fft1d(re, re.copy(), n, **kw)
    assert not over and x[0, 0] == -(1 << (w - 1)) and y[0, 0] == -(1 << (w - 1))


def test_overflow_saturates_and_flags():
    n, w = 16, 16
    re = np.full((1, n), (1 << (w - 1)) - 1, dtype=np.int64)
    x, y, over = fft1d(re, np.zeros_like(re), n, width=w, twiddle_width=16, scaling=(0,) * 4,
                       rounding="trunc")
    assert over
    assert x.max() == (1 << (w - 1)) - 1
    # With 1/2 per stage the butterflies cannot overflow, but a twiddle can:
    # (M, M) rotated by W_16^1 has a real part of 1.31 M. These inputs put
    # (M, M) at in-place position 9 (k1=1, k2=0, n3=1) before the first
    # twiddle stage.
    m = (1 << (w - 1)) - 1
    re = np.zeros((1, n), dtype=np.int64)
    im = np.zeros((1, n), dtype=np.int64)
    for idx, (a, b) in {1: (m, m), 9: (-m - 1, -m - 1), 5: (-m - 1, m), 13: (m, -m - 1)}.items():
        re[0, idx], im[0, idx] = a, b
    x, y, over = fft1d(re, im, n, width=w, twiddle_width=16, scaling=(1,) * 4, rounding="trunc")
    assert over
    assert x.max() <= m and x.min() >= -m - 1
    # the same energy at a quarter of the scale passes without saturation
    x, y, over = fft1d(re // 4, im // 4, n, width=w, twiddle_width=16, scaling=(1,) * 4,
                       rounding="trunc")
    assert not over


def test_input_range_checked():
    with pytest.raises(ValueError, match="16-bit"):
        fft1d(np.array([[1 << 15] * 8]), np.zeros((1, 8), dtype=np.int64), 8, width=16,
              twiddle_width=16, scaling=(1,) * 3, rounding="trunc")
    with pytest.raises(ValueError, match="n=8"):
        fft1d(np.zeros((1, 4)), np.zeros((1, 4)), 8, width=16, twiddle_width=16,
              scaling=(1,) * 3, rounding="trunc")


def test_stage_plan_counts():
    for n in (8, 16, 32, 64, 128, 1024):
        plan = stage_plan(n)
        assert sum(k != "tw" for k, _ in plan) == n.bit_length() - 1
    assert [k for k, _ in stage_plan(64)].count("tw") == 2


@pytest.mark.parametrize("shape", [(64, 64), (32, 32), (64, 128)])
def test_2d_against_numpy(shape, rng):
    h, w = shape
    p = FixedParams(win_w=w, win_h=h)
    re = rng.integers(-2**24, 2**24, shape)
    x, y, over = fft2d(re, np.zeros_like(re), p)
    ref = np.fft.fft2(re) / (w * h)
    sqnr = 10 * np.log10(np.sum(np.abs(ref) ** 2) / np.sum(np.abs(x + 1j * y - ref) ** 2))
    assert sqnr > 90 and not over
    # the inverse at full scale (its output is 1/(W*H) of the sum, like ifft2)
    sr = rng.integers(-2**24, 2**24, shape)
    si = rng.integers(-2**24, 2**24, shape)
    xi, yi, _ = fft2d(sr, si, p, inverse=True)
    ref_i = np.fft.ifft2(sr + 1j * si)
    sqnr = 10 * np.log10(np.sum(np.abs(ref_i) ** 2) / np.sum(np.abs(xi + 1j * yi - ref_i) ** 2))
    assert sqnr > 60
