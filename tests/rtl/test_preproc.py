# SPDX-License-Identifier: BSD-2-Clause
"""Preprocessor in the Amaranth simulator, bit-exact against the model."""

import numpy as np
import pytest

from rtl.spec.params import FixedParams
from rtl.preproc import Preprocessor
from rtl.preproc_model import preprocess


def run(sim, dut, wins, rng=None, idle=0.0, stall=0.0):
    """Each window twice (statistics, then output); returns the outputs and
    the clock of every window's last input pixel."""
    n = dut.params.n_pixels
    items = [{"grey": int(w.flat[k]), "first": int(k == 0), "last": int(k == n - 1)}
             for w in wins for _ in range(2) for k in range(n)]
    out, t_in, _ = sim(dut, items, rng=rng, idle=idle, stall=stall, n_out=n * len(wins),
                       fields=("re", "im", "first", "last"))
    return out, [t for t, it in zip(t_in, items) if it["last"]]


def check(dut, wins, out):
    p = dut.params
    n = p.n_pixels
    for i, w in enumerate(wins):
        x, _ = preprocess(w, p)
        chunk = out[i * n:(i + 1) * n]
        np.testing.assert_array_equal(np.array([c[0] for c in chunk]).reshape(x.shape), x)
        assert all(c[1] == 0 for c in chunk)
        assert [c[2] for c in chunk] == [int(k == 0) for k in range(n)]
        assert [c[3] for c in chunk] == [int(k == n - 1) for k in range(n)]


def windows(rng, h, w, p=None):
    """Every case of the preprocessor for the grey width of ``p`` (default
    8 bits)."""
    g = (p or FixedParams()).grey
    top, dt = g.max, g.dtype
    one = np.zeros((h, w), dt)
    one[h // 3, w // 2] = top
    mid = (top + 1) // 2
    return [rng.integers(0, top + 1, (h, w)).astype(dt),
            np.full((h, w), 200 << g.unit_shift, dt),              # flat
            (rng.integers(0, 2, (h, w)) * top).astype(dt),         # maximum contrast
            one,                                                   # extreme |z|
            np.clip(rng.normal(mid, 3, (h, w)), 0, top).astype(dt)]  # low contrast


def test_small_window_all_cases_with_gaps(rng, stream_sim):
    p = FixedParams(win_w=16, win_h=8, psr_exclude=5)
    dut = Preprocessor(p)
    wins = windows(rng, 8, 16)
    out, _ = run(stream_sim, dut, wins, rng, idle=0.2, stall=0.3)
    check(dut, wins, out)


def test_stats_cycles_between_passes(rng, stream_sim):
    p = FixedParams(win_w=16, win_h=16, psr_exclude=5)
    dut = Preprocessor(p)
    wins = windows(rng, 16, 16)[:2]
    out, t_last = run(stream_sim, dut, wins)
    check(dut, wins, out)
    n = p.n_pixels
    # with no gaps, pass 2 ends n + stats_cycles after pass 1
    assert t_last[1] - t_last[0] == n + dut.stats_cycles


def test_default_64x64(rng, stream_sim):
    dut = Preprocessor(FixedParams())
    wins = [rng.integers(0, 256, (64, 64)).astype(np.uint8)]
    out, _ = run(stream_sim, dut, wins)
    check(dut, wins, out)


def test_10bit_grey_all_cases_with_gaps(rng, stream_sim):
    """A 1024-entry LUT: every 10-bit value addresses its own entry."""
    p = FixedParams(win_w=16, win_h=8, psr_exclude=5, grey_bits=10)
    dut = Preprocessor(p)
    assert len(dut.i.payload.grey) == 10
    wins = windows(rng, 8, 16, p)
    # a ramp in steps of 7: every residue mod 4, i.e. values between the 8-bit levels
    wins.append(np.arange(3, 3 + 128, dtype=np.uint16).reshape(8, 16) * 7 % 1024)
    out, _ = run(stream_sim, dut, wins, rng, idle=0.2, stall=0.3)
    check(dut, wins, out)


def test_rejects_bad_params():
    with pytest.raises(TypeError, match="FixedParams"):
        Preprocessor({"win_w": 64})
