# SPDX-License-Identifier: BSD-2-Clause
"""The measured step table (sim/steps.py): the steps add up to CYCLES, the
scale search's three passes cost the same, the position comes after the
centre pass and before the candidates and the update, and the steps' durations are the units' own."""

import pytest

from rtl.cmul import CorrelationMultiplier
from rtl.spec.params import FixedParams
from sim import steps

P = FixedParams(win_w=16, win_h=16, psr_exclude=5)


@pytest.fixture(scope="module")
def measured():
    return {s: steps.measure_steps(P, s) for s in (0, 20)}


def test_steps_add_up_to_cycles(measured):
    for s, (runs, cycles) in measured.items():
        rows = steps.step_rows(runs)
        table = steps.markdown(rows, cycles, P, s)   # raises unless the sum is CYCLES
        assert f"equals CYCLES: {cycles:,}" in table
        assert all(n > 0 for _, _, n, _ in rows)
        # every step has its name (no sequencer state left unnamed)
        assert all(" " in name for _, name, _, _ in rows), rows


def test_passes_and_order(measured):
    one = steps.step_rows(measured[0][0])
    three = steps.step_rows(measured[20][0])
    assert max(r[0] for r in one) == 1 and max(r[0] for r in three) == 3
    by_pass = [[n for pas, _, n, _ in three if pas == k] for k in (1, 2, 3)]
    # pass 2's read starts at the centre's peak, before its displacement
    # and publish: those clocks are counted there, not in pass 2's first step
    named = {name: n for pas, name, n, _ in three if pas == 0}
    pos = named["the centre pass's displacement at its scale (two shift-and-add products)"]
    pub = named["POSITION and the position interrupt"]
    assert by_pass[0] == by_pass[2]
    assert by_pass[0][1:] == by_pass[1][1:]
    assert by_pass[0][0] == by_pass[1][0] + pos + pub
    # two passes more and the winner's scale, nothing else changes
    assert measured[20][1] - measured[0][1] == sum(by_pass[1]) + sum(by_pass[2]) + named[
        "the winner's scale for the update"]
    # the position comes after the centre pass, before the candidates and the update
    first = {pas: i for i, (pas, *_rest) in reversed(list(enumerate(three)))}
    names = [name for _, name, _, _ in three]
    at = names.index("POSITION and the position interrupt")
    assert first[1] < at < first[2] < first[3] < names.index(
        "update window pass 1 and its statistics")


def test_product_step_at_the_multiplier_rate(measured):
    rows = steps.step_rows(measured[0][0])
    fhc = [n for _, name, n, _ in rows if "F*Hc" in name]
    assert fhc and fhc[0] >= CorrelationMultiplier(P).cycles_per_sample * P.win_w * P.win_h
