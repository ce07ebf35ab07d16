# SPDX-License-Identifier: BSD-2-Clause
"""PS side: initialisation, fixed-point conversion, BRAM layout and driver."""

import numpy as np
import pytest

from rtl.spec.params import FixedParams
from rtl.spec import layout
from sw_ps.driver import PsDriver
from sw_ps.model_io import BramBus, CoefBramModel, PatchBramModel
from sw_ps.float_ref import fft_scaled, preprocess_float
from sw_ps.init import InitConfig, dequantise, init_filter, quantise, quantise_ab

P = FixedParams()


def textured_patch(rng, shape=(96, 96)):
    import cv2
    low = rng.integers(0, 256, (12, 12)).astype(np.float32)
    return np.clip(cv2.resize(low, shape[::-1], interpolation=cv2.INTER_CUBIC), 0, 255).astype(np.uint8)


def test_quantise_is_exactly_rounded():
    vals = np.array([0.5, -0.5, 2.0 ** -63, 3 * 2.0 ** -64, -1.0, 0.999999999, 1.0])
    q, over = quantise(vals, 63, 64)
    assert q[0] == 1 << 62 and q[1] == -(1 << 62)
    assert q[2] == 1
    assert q[3] == 2  # 1.5 ulp -> nearest even
    assert q[4] == -(1 << 63)
    assert q[6] == (1 << 63) - 1 and over  # +1.0 saturates
    np.testing.assert_allclose(dequantise(q[:5], 63), vals[:5], rtol=0, atol=2.0 ** -63)
    with pytest.raises(ValueError, match="non-finite"):
        quantise(np.array([np.nan]), 63, 64)


def test_init_matches_definition_without_perturbation(rng):
    patch = textured_patch(rng)
    a, b = init_filter(patch, P, InitConfig(n_samples=1))
    win = patch[16:80, 16:80].astype(np.float64)
    f = fft_scaled(preprocess_float(win, P), P)
    from rtl.spec.gauss import gauss_spectrum
    np.testing.assert_allclose(a, gauss_spectrum(P) * np.conj(f), atol=1e-15)
    np.testing.assert_allclose(b, np.abs(f) ** 2, atol=1e-15)


def test_b_comes_from_the_preprocessed_window(rng):
    """B is the energy of the same preprocessed sample as A: A/B is then the
    ideal G/F for a single sample."""
    patch = textured_patch(rng)
    a, b = init_filter(patch, P, InitConfig(n_samples=1))
    f = fft_scaled(preprocess_float(patch[16:80, 16:80], P), P)
    from rtl.spec.gauss import gauss_spectrum
    ok = b > 1e-12
    np.testing.assert_allclose((a / b)[ok] * f[ok], gauss_spectrum(P)[ok], rtol=1e-9, atol=1e-12)


def test_warp_does_not_wrap_bright_patches():
    """A bright patch (values near 255) stays bright under the warps: no
    uint8 wrap-around inverts it."""
    patch = np.full((96, 96), 250, np.uint8)
    patch[40:56, 40:56] = 255
    patch[::7, :] = 240
    cfg = InitConfig(n_samples=8, seed=3)
    import cv2
    for m in cfg.warps((48.0, 48.0)):
        w = cv2.warpAffine(patch.astype(np.float64), m, (96, 96), flags=cv2.INTER_LINEAR,
                           borderMode=cv2.BORDER_REFLECT)
        assert w.min() >= 239.0 and w.max() <= 255.0
    a, b = init_filter(patch, P, cfg)
    assert np.all(np.isfinite(a)) and np.all(b >= 0)


def test_init_is_seeded_and_validated(rng):
    patch = textured_patch(rng)
    a1, _ = init_filter(patch, P, InitConfig(seed=5))
    a2, _ = init_filter(patch, P, InitConfig(seed=5))
    a3, _ = init_filter(patch, P, InitConfig(seed=6))
    np.testing.assert_array_equal(a1, a2)
    assert not np.array_equal(a1, a3)
    with pytest.raises(ValueError, match=r"\(64, 64\)"):
        init_filter(patch[:64, :64], P)
    with pytest.raises(TypeError, match="uint8"):
        init_filter(patch.astype(float), P)
    with pytest.raises(ValueError, match="n_samples=0"):
        InitConfig(n_samples=0)


def test_constant_patch_gives_zero_b_and_defined_output():
    a, b = init_filter(np.zeros((96, 96), np.uint8), P)
    assert np.all(a == 0) and np.all(b == 0)
    ar, ai, bq, over = quantise_ab(a, b, P)
    assert not over and all(int(v) == 0 for v in bq.flat)


def test_layout_addresses():
    assert layout.coef_address(0, 0, layout.PART_A_RE, 0, P) == 0
    assert layout.coef_address(0, 0, layout.PART_B, 1, P) == 20
    assert layout.coef_address(32, 0, 0, 0, P) == 32 * 64
    assert layout.coef_address(0, 1, 0, 0, P) == 33 * 64
    assert layout.coef_aperture(P) == 256 * 1024
    assert layout.patch_aperture(P) == 16 * 1024
    with pytest.raises(ValueError, match="u=33"):
        layout.coef_address(33, 0, 0, 0, P)


def test_driver_round_trip_through_bram_bus(rng):
    patch = textured_patch(rng)
    pmem = PatchBramModel(P)
    pmem.load(patch)
    cmem = CoefBramModel(P)
    drv = PsDriver(BramBus(pmem, layout.patch_aperture(P)),
                   BramBus(cmem, layout.coef_aperture(P)), P, InitConfig(n_samples=4))
    np.testing.assert_array_equal(drv.read_patch(), patch)
    ar, ai, bq = drv.initialise()
    back = drv.read_coefficients()
    for part, arr in ((layout.PART_A_RE, ar), (layout.PART_A_IM, ai), (layout.PART_B, bq)):
        assert all(int(x) == int(y) for x, y in zip(back[part].flat, arr.flat))
    # Hc parts are read-only from the PS
    base = layout.coef_address(1, 1, layout.PART_H_RE, 0, P)
    drv.coef_bus.write32(base, 0x12345678)
    assert drv.coef_bus.read32(base) == 0
    # byte strobes
    addr = layout.coef_address(2, 3, layout.PART_A_RE, 0, P)
    drv.coef_bus.write32(addr, 0xAABBCCDD)
    drv.coef_bus.write32(addr, 0x11223344, strb=0b0101)
    assert drv.coef_bus.read32(addr) == 0xAA22CC44


def test_bram_bus_rejects_bad_accesses():
    c = BramBus(CoefBramModel(P), layout.coef_aperture(P))
    with pytest.raises(ValueError, match="0x3 is not 32-bit aligned"):
        c.read32(3)
    with pytest.raises(ValueError, match="outside"):
        c.write32(layout.coef_aperture(P), 0)
    with pytest.raises(ValueError, match="32-bit word"):
        c.write32(0, 1 << 32)


P10 = FixedParams(grey_bits=10)


@pytest.mark.parametrize("p", [P, P10, FixedParams(win_w=16, win_h=8, psr_exclude=5, grey_bits=10)],
                         ids=["64-8bit", "64-10bit", "16x8-10bit"])
def test_patch_layout_round_trip(p, rng):
    g = p.grey
    patch = rng.integers(0, g.max + 1, (p.patch_h, p.patch_w)).astype(g.dtype)
    words = layout.patch_words(patch, p)
    n = p.patch_w * p.patch_h
    assert len(words) == layout.patch_word_count(p) == -(-n * g.bytes // 4)
    assert [a for a, _ in words] == list(range(0, 4 * len(words), 4))
    assert 4 * len(words) <= layout.patch_aperture(p) < 8 * len(words)
    mem = dict(words)
    back = layout.patch_from_words(mem.__getitem__, p)
    assert back.dtype == np.dtype(g.dtype)
    np.testing.assert_array_equal(back, patch)
    # pixel k sits at byte g.bytes * k, little endian
    k = 5
    a, off = divmod(g.bytes * k, 4)
    assert (mem[4 * a] >> (8 * off)) & ((1 << (8 * g.bytes)) - 1) == patch.flat[k]
    # without params the dtype says the layout
    assert layout.patch_words(patch) == words


def test_patch_layout_sizes_and_checks():
    assert layout.patch_pixels_per_word(P) == 4 and layout.patch_pixels_per_word(P10) == 2
    assert layout.patch_word_count(P) == 96 * 96 // 4
    assert layout.patch_word_count(P10) == 96 * 96 // 2
    assert layout.patch_aperture(P) == 16 * 1024 and layout.patch_aperture(P10) == 32 * 1024
    patch = np.zeros((96, 96), np.uint16)
    with pytest.raises(TypeError, match="uint16 is not the uint8 of grey_bits=8"):
        layout.patch_words(patch, P)
    patch[1, 2] = 1024
    with pytest.raises(ValueError, match="1024, above the grey maximum 1023"):
        layout.patch_words(patch, P10)
    with pytest.raises(ValueError, match=r"\(96, 95\)"):
        layout.patch_words(patch[:, :95], P10)
    with pytest.raises(TypeError, match="uint8 or uint16"):
        layout.patch_words(patch.astype(np.int32))


def test_init_10bit_patch(rng):
    """A 10-bit patch is taken in 8-bit units: four times an 8-bit patch
    gives the 8-bit filter exactly; in-between values change it."""
    patch = textured_patch(rng)
    cfg = InitConfig(n_samples=4)
    a8, b8 = init_filter(patch, P, cfg)
    a10, b10 = init_filter(patch.astype(np.uint16) * 4, P10, cfg)
    np.testing.assert_array_equal(a10, a8)
    np.testing.assert_array_equal(b10, b8)
    fine = patch.astype(np.uint16) * 4 + rng.integers(0, 4, patch.shape).astype(np.uint16)
    a, _ = init_filter(fine, P10, cfg)
    assert not np.array_equal(a, a8)
    with pytest.raises(TypeError, match="uint16"):
        init_filter(patch, P10)
    with pytest.raises(ValueError, match="above the 10-bit grey maximum"):
        init_filter(np.full((96, 96), 1024, np.uint16), P10)


def test_driver_round_trip_10bit(rng):
    patch = (textured_patch(rng).astype(np.uint16) * 4
             + rng.integers(0, 4, (96, 96)).astype(np.uint16))
    pmem = PatchBramModel(P10)
    pmem.load(patch)
    drv = PsDriver(BramBus(pmem, layout.patch_aperture(P10)),
                   BramBus(CoefBramModel(P10), layout.coef_aperture(P10)), P10,
                   InitConfig(n_samples=2))
    got = drv.read_patch()
    assert got.dtype == np.uint16
    np.testing.assert_array_equal(got, patch)
    ar, ai, bq = drv.initialise()
    want = drv.compute(patch)
    assert all(int(x) == int(y) for x, y in zip(ar.flat, want[0].flat))
