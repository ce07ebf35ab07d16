# SPDX-License-Identifier: BSD-2-Clause
"""Per-function bit-exact models: preprocessing, correlation product, peak
and PSR, update and division; each against exact rationals or float64."""

from fractions import Fraction
import math

import numpy as np
import pytest

from rtl.cmul_model import cmul_model, expand_half
from rtl.spec.fixed import to_object
from rtl.spec.gauss import gauss_quadrant, gauss_spectrum, gauss_table
from rtl.spec.params import FixedParams
from rtl.peak_model import displacement, peak_model, psr_model
from rtl.preproc_model import hann_table, log_lut, preprocess
from rtl.stream.grey_model import grey_exact, grey_model, grey_units
from rtl.stream.window_model import extract_window
from rtl.update_model import divide_model, update_model
from sw_ps.float_ref import preprocess_float, psr_float

P = FixedParams()
P10 = FixedParams(grey_bits=10)


def test_grey_weights_rounding_and_saturation():
    rgb = np.array([[[255, 255, 255], [0, 0, 0], [10, 20, 30], [1, 1, 1]]], dtype=np.uint8)
    g = grey_model(rgb)
    assert list(g[0]) == [255, 0, (77 * 10 + 150 * 20 + 29 * 30 + 128) >> 8, 1]
    assert grey_model(np.full((1, 1, 3), 255, np.uint8), (255, 255, 255))[0, 0] == 255
    assert grey_model(np.full((1, 1, 3), 200, np.uint8), (0, 0, 256 - 1))[0, 0] == (255 * 200 + 128) >> 8
    with pytest.raises(ValueError, match="256"):
        grey_model(rgb, (256, 0, 0))
    with pytest.raises(TypeError, match="float64"):
        grey_model(rgb.astype(np.float64))


def test_window_edge_replication():
    img = np.arange(20 * 30, dtype=np.int64).reshape(20, 30)
    w = extract_window(img, 0, 0, 8, 8)
    assert w[0, 0] == img[0, 0] and w[4, 4] == img[0, 0] and w[7, 7] == img[3, 3]
    w = extract_window(img, 29, 19, 8, 8)
    assert w[7, 7] == img[19, 29] and w[0, 0] == img[15, 25]
    w = extract_window(img, 100, -50, 8, 8)  # far outside: all the corner pixel
    assert np.all(w == img[0, 29])


def test_tables():
    lut = log_lut(P)
    assert lut[0] == 0 and lut[255] == round(math.log(256) * 2 ** P.log_frac)
    assert np.all(np.diff(lut) > 0) and lut.max() < 1 << P.log_width
    h = hann_table(P)
    np.testing.assert_array_equal(h, h[::-1, ::-1])
    ref = np.outer(np.hanning(64), np.hanning(64)) * 2 ** P.hann_bits
    assert np.abs(h - ref).max() <= 0.5 + 1e-9
    g = gauss_table(P, half=False)
    np.testing.assert_array_equal(g[:, 1:], g[:, 1:][:, ::-1])
    assert np.abs(g / 2.0 ** 30 - gauss_spectrum(P)).max() < 2.0 ** -30
    assert gauss_quadrant(P).max() < 1 << 30


def test_preprocess_against_float(rng):
    for _ in range(5):
        pix = rng.integers(0, 256, (64, 64)).astype(np.uint8)
        x, st = preprocess(pix, P)
        ref = preprocess_float(pix.astype(np.float64), P)
        err = np.abs(x / 2.0 ** P.fft_frac - ref).max()
        assert err < 2e-3, err  # log LUT step 2^-12 over std ~ 0.5..1
        assert not st["overflow"]


def test_preprocess_flat_and_nearly_flat():
    x, st = preprocess(np.full((64, 64), 77, np.uint8), P)
    assert st["inv"] == 0 and not np.any(x)
    x, st = preprocess(np.zeros((64, 64), np.uint8), P)
    assert not np.any(x)
    pix = np.zeros((64, 64), np.uint8)
    pix[10, 10] = 255  # one bright pixel: |z| = sqrt(N-1) ~ 64, the extreme
    x, st = preprocess(pix, P)
    assert not st["overflow"] and np.abs(x).max() < 2 ** 31


def test_preprocess_bad_input():
    with pytest.raises(TypeError, match="uint8"):
        preprocess(np.zeros((64, 64)), P)
    with pytest.raises(ValueError, match=r"\(32, 64\)"):
        preprocess(np.zeros((32, 64), np.uint8), P)


def test_grey_10bit_rounding_and_saturation():
    rgb = np.array([[[255, 255, 255], [0, 0, 0], [10, 20, 30], [1, 1, 1]]], dtype=np.uint8)
    g = grey_model(rgb, P10.grey_weights, 10)
    assert g.dtype == np.uint16
    assert list(g[0]) == [1020, 0, (77 * 10 + 150 * 20 + 29 * 30 + 32) >> 6, 4]
    # weights summing above 256 saturate at 1023, not 255
    assert grey_model(np.full((1, 1, 3), 255, np.uint8), (255, 255, 255), 10)[0, 0] == 1023
    assert grey_model(np.full((1, 1, 3), 200, np.uint8), (0, 0, 255), 10)[0, 0] == \
        (255 * 200 + 32) >> 6
    with pytest.raises(ValueError, match="grey_bits=9"):
        grey_model(rgb, P.grey_weights, 9)


#: Grey and grey + LUT against float64, measured on 2**20 uniform random RGB
#: pixels (default weights, which sum to 256): max and RMS error of the grey
#: in 8-bit units, and of ``LUT[grey] / 2**log_frac`` against
#: ``ln(1 + exact grey)``. The grey's bound is half its LSB (reached); the
#: LUT alone adds at most 2**-(log_frac + 1) = 3.1e-5.
GREY_ERRORS = {8: dict(grey_max=0.5, grey_rms=0.2885, log_max=0.1735, log_rms=0.00346),
               10: dict(grey_max=0.125, grey_rms=0.0722, log_max=0.0551, log_rms=0.00087)}


def grey_and_lut_errors(rgb, p):
    """The measured errors of the grey and LUT stages (see GREY_ERRORS)."""
    exact = grey_exact(rgb, p.grey_weights)
    g = grey_model(rgb, p.grey_weights, p.grey_bits)
    eg = grey_units(g, p.grey_bits) - exact
    el = log_lut(p)[g] / float(1 << p.log_frac) - np.log1p(exact)
    rms = lambda e: float(np.sqrt(np.mean(e ** 2)))
    return dict(grey_max=float(np.abs(eg).max()), grey_rms=rms(eg),
                log_max=float(np.abs(el).max()), log_rms=rms(el))


@pytest.mark.parametrize("bits", [8, 10])
def test_grey_and_lut_against_float64(bits, rng):
    p = FixedParams(grey_bits=bits)
    got = grey_and_lut_errors(rng.integers(0, 256, (1 << 20, 3), dtype=np.uint8), p)
    print(f"grey_bits={bits}: " + ", ".join(f"{k} {v:.4g}" for k, v in got.items()))
    want = GREY_ERRORS[bits]
    lsb = 0.5 / (1 << p.grey.unit_shift)
    # half an LSB is the bound of round half up, and a random sample reaches it
    assert lsb - 1e-9 <= got["grey_max"] <= lsb + 1e-9
    for k in ("grey_rms", "log_max", "log_rms"):
        assert got[k] <= 1.5 * want[k], (k, got[k])
        assert got[k] >= want[k] / 1.5, (k, got[k])
    lut_alone = log_lut(p) / float(1 << p.log_frac) - np.log1p(
        np.arange(p.grey.lut_depth) / float(1 << p.grey.unit_shift))
    assert np.abs(lut_alone).max() <= 2.0 ** -(p.log_frac + 1)


def test_10bit_lut_extends_the_8bit_one():
    lut8, lut10 = log_lut(P), log_lut(P10)
    assert len(lut8) == 256 and len(lut10) == 1024
    # g' = g / 4 exactly: every fourth entry is the 8-bit table
    np.testing.assert_array_equal(lut10[::4], lut8)
    assert lut10[1023] == round(math.log1p(1023 / 4) * 2 ** P10.log_frac)
    assert np.all(np.diff(lut10) > 0) and lut10.max() < 1 << P10.log_width
    assert P10.log_width == P.log_width


@pytest.mark.parametrize("p", [P, P10, FixedParams(win_w=1024, win_h=1024, grey_bits=10)],
                         ids=["64x64-8", "64x64-10", "1024x1024-10"])
def test_statistics_widths_hold(p):
    """The widths of docs/fixed_point.md section 3, derived from log_width
    and the window, hold the largest sums the LUT can give."""
    from rtl.preproc import Preprocessor
    d = Preprocessor(p)
    n, lmax = p.n_pixels, int(log_lut(p).max())
    assert n * lmax < 1 << d._s1w and n * lmax ** 2 < 1 << d._s2w
    assert n * n * lmax ** 2 < 1 << d._vw and math.isqrt(n * n * lmax ** 2) < 1 << d._rw
    if p.n_pixels == 4096:
        assert (p.log_width, d._s1w, d._s2w) == (17, 29, 46) and n * n * lmax ** 2 < 1 << 58


def test_preprocess_10bit_against_float(rng):
    for _ in range(3):
        pix = rng.integers(0, 1024, (64, 64)).astype(np.uint16)
        x, st = preprocess(pix, P10)
        ref = preprocess_float(grey_units(pix, 10), P10)
        err = np.abs(x / 2.0 ** P10.fft_frac - ref).max()
        assert err < 2e-3, err
        assert not st["overflow"]
    # a window of 8-bit values times 4 is the 8-bit window, bit for bit
    pix8 = rng.integers(0, 256, (64, 64)).astype(np.uint8)
    x8, _ = preprocess(pix8, P)
    x10, _ = preprocess(pix8.astype(np.uint16) * 4, P10)
    np.testing.assert_array_equal(x10, x8)


def test_preprocess_10bit_bad_input():
    with pytest.raises(TypeError, match="uint16"):
        preprocess(np.zeros((64, 64), np.uint8), P10)
    pix = np.zeros((64, 64), np.uint16)
    pix[3, 4] = 1024
    with pytest.raises(ValueError, match="1024, above the 10-bit grey maximum 1023"):
        preprocess(pix, P10)


def test_cmul_expands_half_plane_hermitian(rng):
    hr = to_object(rng.integers(-2**40, 2**40, (64, 33)))
    hi = to_object(rng.integers(-2**40, 2**40, (64, 33)))
    fr_, fi_ = expand_half(hr, hi, P)
    full = np.array(fr_, dtype=np.float64) + 1j * np.array(fi_, dtype=np.float64)
    # H(u, v) = conj H(-u, -v) for the mirrored half
    for v, u in [(3, 40), (0, 63), (63, 33), (10, 50)]:
        assert full[v, u] == np.conj(full[(-v) % 64, (-u) % 64])


def test_cmul_exact(rng):
    fr = rng.integers(-2**31, 2**31, (64, 64))
    fi = rng.integers(-2**31, 2**31, (64, 64))
    hr = to_object(rng.integers(-2**40, 2**40, (64, 33)))
    hi = to_object(rng.integers(-2**40, 2**40, (64, 33)))
    pr, pi, over = cmul_model(fr, fi, hr, hi, P)
    er, ei = expand_half(hr, hi, P)
    s = P.cmul_shift
    for (v, u) in [(0, 0), (5, 7), (63, 63), (31, 40)]:
        a, b, c, d = int(fr[v, u]), int(fi[v, u]), int(er[v, u]), int(ei[v, u])
        want_r = math.floor(Fraction(a * c - b * d, 1 << s) + Fraction(1, 2))
        want_r = max(min(want_r, 2**31 - 1), -2**31)
        assert pr[v, u] == want_r
    assert over  # these magnitudes saturate somewhere


def test_peak_tie_rule_and_wrap():
    r = np.zeros((64, 64), dtype=np.int64)
    r[10, 5] = 7
    r[3, 60] = 7  # same value, earlier in raster order
    assert peak_model(r) == (3, 60, 7)
    assert displacement(60, 3, P) == (-4, 3)
    assert displacement(32, 31, P) == (-32, 31)
    assert displacement(0, 0, P) == (0, 0)


def test_psr_against_float(rng):
    for _ in range(5):
        r = rng.normal(0, 2**18, (64, 64)).astype(np.int64)
        r[20, 30] = 2**24
        py, px, peak = peak_model(r)
        psr, parts = psr_model(r, py, px, P)
        ref = psr_float(r.astype(np.float64), P)[3]
        assert abs(psr / P.psr_scale - ref) < 2e-4 * ref + 2.0 ** -15


def test_psr_wraps_and_edge_cases():
    r = np.zeros((64, 64), dtype=np.int64)
    r[0, 0] = 1000
    r[63, 63] = 999  # inside the excluded square (wrapped) -> sidelobe all zero
    psr, parts = psr_model(r, 0, 0, P)
    assert parts["D"] == 0 and psr == 2**32 - 1
    r2 = np.full((64, 64), 5, dtype=np.int64)
    psr, _ = psr_model(r2, 0, 0, P)
    assert psr == 0  # peak equal to the mean
    ex = P.psr_exclude // 2
    assert ex == 5


def test_update_exact_and_shifts(rng):
    shape = (64, 33)
    a_re = to_object(rng.integers(-2**62, 2**62, shape))
    a_im = to_object(rng.integers(-2**62, 2**62, shape))
    b = to_object(rng.integers(0, 2**62, shape))
    # |F| <= 1 (Q7.24) for a normalised window, so the terms fit Q0.63
    fr = rng.integers(-2**23, 2**23, shape)
    fi = rng.integers(-2**23, 2**23, shape)
    g = gauss_table(P)
    nr, ni, nb, sat = update_model(a_re, a_im, b, fr, fi, g, P)
    for v, u in [(0, 0), (1, 2), (63, 32)]:
        A = Fraction(int(a_re[v, u]))
        T = Fraction(int(g[v, u]) * int(fr[v, u]), 1 << 54) * (1 << 63)
        want = A - math.floor(A / 8) + T / 8
        assert want.denominator == 1 and nr[v, u] == max(min(int(want), 2**63 - 1), -2**63)
        Bv = Fraction(int(b[v, u]))
        TB = Fraction(int(fr[v, u]) ** 2 + int(fi[v, u]) ** 2, 1 << 48) * (1 << 63)
        assert nb[v, u] == min(int(Bv - math.floor(Bv / 8) + TB / 8), 2**63 - 1)


def test_update_saturates():
    one = np.full((1, 1), 2**63 - 1, dtype=object)
    f = np.full((1, 1), 2**31 - 1, dtype=np.int64)
    g = np.full((1, 1), 2**30 - 1, dtype=np.int64)
    nr, ni, nb, sat = update_model(one, -one, one, f, f, g, P)
    assert sat and nb[0, 0] == 2**63 - 1 and nr[0, 0] == 2**63 - 1


def test_divide_rules():
    p0 = P.replace(reg=0.0)
    a_re = np.array([[5 << 40, -(5 << 40), 7, 1 << 62]], dtype=object)
    a_im = np.array([[1, 2, 3, -(1 << 62)]], dtype=object)
    b = np.array([[1 << 40, 1 << 40, 0, 1]], dtype=object)
    hr, hi, div0 = divide_model(a_re, a_im, b, p0)
    assert div0
    assert hr[0, 0] == 5 << 32 and hr[0, 1] == -(5 << 32)  # symmetric truncation
    assert hr[0, 2] == 0 and hi[0, 2] == 0                 # B = 0 -> 0
    assert hr[0, 3] == 2**63 - 1 and hi[0, 3] == -(2**63 - 1)  # saturated, symmetric
    # truncation toward zero
    hr, hi, _ = divide_model(np.array([[-1]], dtype=object), np.array([[1]], dtype=object),
                             np.array([[3 << 32]], dtype=object), p0)
    assert hr[0, 0] == 0 and hi[0, 0] == 0
    # with the default regulariser, B = 0 is not a division by zero
    hr, hi, div0 = divide_model(np.array([[1 << 20]], dtype=object), np.array([[0]], dtype=object),
                                np.array([[0]], dtype=object), P)
    assert not div0 and hr[0, 0] == ((1 << 20) << 32) // P.reg_q
