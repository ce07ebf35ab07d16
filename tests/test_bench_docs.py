# SPDX-License-Identifier: BSD-2-Clause
"""``make bench --docs``: the speed table in docs/simulation.md is one run's,
written between markers, and a file without them is refused."""

import pytest

from rtl.flow.tools import replace_block
from sim import bench

RES = {
    "sim_cycles_per_s": {"verilator_cpp": 1200000, "verilator_fast": 300000,
                         "verilator_cocotb": 30000, "icarus": 15000},
    "sim_s_per_4k_frame": {"verilator_cpp": 2.1, "verilator_fast": 8.2,
                           "verilator_cocotb": 82.5, "icarus": 165.0},
    "verilator_cpp_wall_cycles_per_s": 1100000, "model_frames_per_s": 600.0,
    "model_frames_per_s_numpy": 70.0, "worst_case_cycles_per_frame": 224707,
    "hw_fps_processing_bound": 660.9, "frame_budget_cycles": 2475000,
    "position_latency_clocks": 197046, "position_latency_us": 1326.9,
}


def test_block_replaced_between_markers(tmp_path):
    doc = tmp_path / "sim.md"
    doc.write_text(f"head\n{bench.BEGIN}\nold table\n{bench.END}\ntail\n")
    replace_block(doc, bench.docs_block(RES), bench.BEGIN, bench.END)
    text = doc.read_text()
    assert text.startswith("head\n") and text.endswith("\ntail\n") and "old table" not in text
    assert "| 1 200 000 | 2.1 |" in text and "4.0 times the cocotb bench's fast path" in text
    assert "ran at 1 100 000 clocks/s" in text and "224 707 clocks" in text
    assert "published 197 046 clocks (1326.9 us) after" in text
    assert "(PS driver, the model, the video checks)" not in text   # commas kept in prose
    assert "Python (the PS driver, the model, the video checks)" in text


@pytest.mark.parametrize("body", ["no markers\n", f"{bench.END}\n{bench.BEGIN}\n",
                                  f"{bench.BEGIN}\n{bench.BEGIN}\n{bench.END}\n"])
def test_markers_required(tmp_path, body):
    doc = tmp_path / "sim.md"
    doc.write_text(body)
    with pytest.raises(ValueError, match="must hold the markers"):
        replace_block(doc, "x", bench.BEGIN, bench.END)


def test_frame_block_replaced_between_its_markers(tmp_path):
    doc = tmp_path / "core.md"
    doc.write_text(f"head\n{bench.BEGIN}\nspeeds\n{bench.END}\n{bench.FRAME_BEGIN}\nold\n"
                   f"{bench.FRAME_END}\ntail\n")
    replace_block(doc, bench.frame_block(RES), bench.FRAME_BEGIN, bench.FRAME_END)
    text = doc.read_text()
    assert "old" not in text and "speeds" in text and text.endswith("\ntail\n")
    assert "| 224 707 | 9.1 % of the 2 475 000-clock frame |" in text
    assert "| 197 046 | 1326.9 us |" in text


def test_docs_have_the_blocks():
    from pathlib import Path
    docs = Path(__file__).resolve().parents[1] / "docs"
    text = (docs / "simulation.md").read_text()
    assert text.count(bench.BEGIN) == 1 and text.count(bench.END) == 1
    text = (docs / "core.md").read_text()
    assert text.count(bench.FRAME_BEGIN) == 1 and text.count(bench.FRAME_END) == 1
    from sim import steps
    assert text.count(steps.BEGIN) == 1 and text.count(steps.END) == 1
