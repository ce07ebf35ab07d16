# SPDX-License-Identifier: BSD-2-Clause
"""`make lint` as a test: verilator --lint-only -Wall on the emitted top
level, with only the documented waivers of rtl/flow/lint_waivers.vlt."""

from rtl.flow.simulators import BUILD
from rtl.flow.build import emit_top, lint


def test_lint_clean():
    path = emit_top(BUILD / "lint" / "mosse_tracker.v")
    ok, counts, text = lint(path)
    assert ok, text
    # the waivers never hide a kind that says something is wrong with the design
    assert not {"LATCH", "COMBDLY", "UNDRIVEN", "BLKSEQ", "UNOPTFLAT", "PROCASSINIT"} & set(counts)
