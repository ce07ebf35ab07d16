# SPDX-License-Identifier: BSD-2-Clause
"""The bit-exact model against float64, held to 3x the figures that
docs/fixed_point.md states (measured on the default sequence)."""

from sim.accuracy import measure
from sim.scenes import DEFAULT_SEQUENCE, get_scene

STATED = dict(pre_max_abs=3.8e-4, fft_max_abs=4.8e-5, h_rel_median=1.3e-4, h_rel_p99=1.3e-3,
              h_sae=4.4e-5, resp_max_abs=2.5e-5, resp_sae=1.4e-2, psr_rel=3.6e-5,
              a_rel_max=8.8e-5, b_rel_max=1.3e-4)


#: Each stage's response error alone and the worst frame's tie margin over
#: the chain's error (docs/fixed_point.md, "Error budget against the tie margin").
STAGES_STATED = {"preprocessing": 2.5e-5, "forward FFT": 2.0e-6, "filter Hc": 7.2e-6,
                 "product and inverse FFT": 4.8e-6}
TIE_RATIO_STATED = 149


def test_errors_within_stated_tolerance():
    r = measure(get_scene(DEFAULT_SEQUENCE, frames=10), frames=10)
    for key, stated in STATED.items():
        assert r[key] <= 3 * stated, (key, r[key], stated)
    assert r["peak_index_mismatches"] == 0
    assert set(r["budget"]) == set(STAGES_STATED)
    for st, stated in STAGES_STATED.items():
        assert 0 < r["budget"][st] <= 3 * stated, (st, r["budget"][st], stated)
    assert r["tie_ratio"] >= TIE_RATIO_STATED / 3, r["tie_ratio"]
