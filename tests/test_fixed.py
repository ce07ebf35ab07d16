# SPDX-License-Identifier: BSD-2-Clause
from fractions import Fraction
import math

import numpy as np
import pytest

from rtl.spec.fixed import round_shift, saturate, to_object


def ref_round(x, s, mode):
    q = Fraction(x, 1 << s)
    fl = math.floor(q)
    frac = q - fl
    if mode == "trunc":
        return fl
    if mode == "half_up":
        return fl + (1 if frac >= Fraction(1, 2) else 0)
    if frac > Fraction(1, 2):
        return fl + 1
    if frac < Fraction(1, 2):
        return fl
    return fl if fl % 2 == 0 else fl + 1


@pytest.mark.parametrize("mode", ["trunc", "half_up", "convergent"])
def test_round_shift_matches_exact_rationals(mode, rng):
    xs = list(range(-40, 41)) + [int(v) for v in rng.integers(-2**61, 2**61, 300)]
    for s in (1, 2, 3, 7, 16):
        arr = np.array(xs, dtype=np.int64)
        got = round_shift(arr, s, mode)
        ref = [ref_round(x, s, mode) for x in xs]
        np.testing.assert_array_equal(got, np.array(ref, dtype=np.int64))
        # scalar and object paths agree with the int64 path
        assert [round_shift(x, s, mode) for x in xs] == ref
        np.testing.assert_array_equal(round_shift(to_object(arr), s, mode).astype(np.int64), got)


def test_round_shift_left_and_bad_mode():
    assert round_shift(3, 0, "trunc") == 3
    assert round_shift(3, -2, "half_up") == 12
    with pytest.raises(ValueError, match="'nearest'"):
        round_shift(1, 1, "nearest")


def test_saturate_flags_and_symmetric():
    x, over = saturate(np.array([-200, 5, 200]), 8)
    np.testing.assert_array_equal(x, [-128, 5, 127])
    assert over
    x, over = saturate(np.array([-128]), 8, symmetric=True)
    assert x[0] == -127 and over
    assert saturate(5, 8) == (5, False)


def test_object_products_are_exact_where_int64_wraps(rng):
    """64-bit by 64-bit products as the coefficient path forms them: the
    object-array path equals Python's exact ints, and int64 would not."""
    a = rng.integers(-2**63, 2**63 - 1, 200, dtype=np.int64, endpoint=True)
    b = rng.integers(-2**63, 2**63 - 1, 200, dtype=np.int64, endpoint=True)
    exact = [int(x) * int(y) for x, y in zip(a, b)]
    got = to_object(a) * to_object(b)
    assert list(got) == exact
    with np.errstate(over="ignore"):
        wrapped = a * b
    assert any(int(w) != e for w, e in zip(wrapped, exact))
    # and sums of such products then rounded stay exact
    s = round_shift(to_object(a) * to_object(b) - to_object(b) * to_object(a[::-1]), 32, "half_up")
    ref = [ref_round(int(x) * int(y) - int(y) * int(z), 32, "half_up") for x, y, z in zip(a, b, a[::-1])]
    assert list(s) == ref
