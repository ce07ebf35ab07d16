# SPDX-License-Identifier: BSD-2-Clause
import pytest

from rtl.spec.params import FixedParams


def test_defaults_follow_the_paper():
    p = FixedParams()
    assert (p.win_w, p.win_h) == (64, 64)
    assert p.fft_width == 32 and p.coef_width == 64 and p.coef_frac == 63
    assert p.eta_shift == 3
    assert (p.patch_w, p.patch_h) == (96, 96)
    assert p.n_coef == 64 * 33
    assert p.gauss_shift == 5  # sum(g) ~ 2*pi*sigma^2 = 25.1 < 32


@pytest.mark.parametrize("field,value", [("win_w", 48), ("win_h", 100), ("win_w", 4),
                                         ("win_h", 2048), ("win_w", 64.0)])
def test_window_not_power_of_two(field, value):
    with pytest.raises(ValueError, match=f"{field}={value!r}"):
        FixedParams(**{field: value})


def test_non_square_is_allowed():
    p = FixedParams(win_w=128, win_h=64)
    assert (p.big_w, p.big_h) == (256, 128)
    assert p.half_w == 65


@pytest.mark.parametrize("kw,match", [
    (dict(fft_rounding="nearest"), "fft_rounding='nearest'"),
    (dict(grey_weights=(1, 2)), "grey_weights"),
    (dict(grey_weights=(300, 0, 0)), "grey_weights"),
    (dict(coef_frac=64), "coef_frac"),
    (dict(psr_exclude=10), "psr_exclude"),
    (dict(fft_row_scaling=(1, 1)), "fft_row_scaling"),
    (dict(reg=-1.0), "reg"),
    (dict(gauss_sigma=0.0), "gauss_sigma"),
])
def test_bad_values(kw, match):
    with pytest.raises(ValueError, match=match):
        FixedParams(**kw)


def test_unknown_parameter_named():
    with pytest.raises(ValueError, match="fft_widht"):
        FixedParams.from_dict({"fft_widht": 24})
    with pytest.raises(ValueError, match="bogus"):
        FixedParams().replace(bogus=1)
    with pytest.raises(TypeError):
        FixedParams(bogus=1)


def test_frozen():
    with pytest.raises(Exception):
        FixedParams().win_w = 32


def test_frame_widths_follow_the_limits():
    from rtl.spec import params as sp
    # today's widths: 13-bit columns, 12-bit rows, 15-bit signed coordinates
    assert (sp.X_WIDTH, sp.Y_WIDTH, sp.COORD_WIDTH) == (13, 12, 15)
    assert sp.MAX_FRAME_WIDTH < 1 << sp.X_WIDTH and sp.MAX_FRAME_HEIGHT < 1 << sp.Y_WIDTH
    # a window reaching a window side beyond the frame still fits a coordinate
    assert sp.MAX_FRAME_WIDTH + sp.MAX_WINDOW < 1 << (sp.COORD_WIDTH - 1)
    assert sp.MAX_FRAME_HEIGHT + sp.MAX_WINDOW < 1 << (sp.COORD_WIDTH - 1)


@pytest.mark.parametrize("kw,exc,match", [
    (dict(max_width=4094, max_height=10), ValueError, "max_width=4094"),
    (dict(max_width=8192, max_height=10), ValueError, "max_width=8192"),
    (dict(max_width=64, max_height=4096), ValueError, "max_height=4096"),
    (dict(max_width=64.0, max_height=10), TypeError, "max_width=64.0"),
    (dict(max_width=64, max_height=True), TypeError, "max_height=True"),
])
def test_check_frame_limits(kw, exc, match):
    from rtl.spec.params import check_frame_limits
    with pytest.raises(exc, match=match):
        check_frame_limits(**kw)


def test_check_window_is_the_params_rule():
    from rtl.spec.params import check_window
    check_window("w", 8)
    with pytest.raises(ValueError, match="w=2048"):
        check_window("w", 2048)


def test_psr_scale():
    assert FixedParams().psr_scale == 65536
    assert FixedParams(psr_frac=12).psr_scale == 4096


@pytest.mark.parametrize("value", [9, 16, 0, "10", 10.0, True])
def test_bad_grey_bits(value):
    with pytest.raises(ValueError, match=f"grey_bits={value!r} must be one of 8, 10"):
        FixedParams(grey_bits=value)


@pytest.mark.parametrize("bits,fmt", [
    (8, dict(max=255, shift=8, half=128, unit_shift=0, lut_depth=256, bytes=1, dtype="uint8")),
    (10, dict(max=1023, shift=6, half=32, unit_shift=2, lut_depth=1024, bytes=2,
              dtype="uint16")),
])
def test_grey_format(bits, fmt):
    g = FixedParams(grey_bits=bits).grey
    assert g.bits == bits and {k: getattr(g, k) for k in fmt} == fmt
    # the grey keeps the top grey_bits of the 16 fractional bits of the weighted sum
    assert g.shift + g.bits == 16 and g.half == 1 << (g.shift - 1)
    assert (g.max + 1) >> g.unit_shift == 256


@pytest.mark.parametrize("bits", [8, 10])
@pytest.mark.parametrize("log_frac", [4, 9, 14])
def test_log_width_holds_the_lut(bits, log_frac):
    """``log_width`` is exactly the width of the largest LUT entry."""
    from rtl.preproc_model import log_lut
    p = FixedParams(grey_bits=bits, log_frac=log_frac)
    assert int(log_lut(p).max()).bit_length() == p.log_width
