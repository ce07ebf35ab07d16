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
