# SPDX-License-Identifier: BSD-2-Clause
"""pytest entry of the full-system co-simulation (sim/cosim/system_tb.py):
frames through the emitted Verilog, the PS side run by the PS driver's own
sequences (sw_ps.driver over AXI), every frame's position, peak and PSR equal
to the bit-exact model's, the output video checked (on Icarus, every frame's
but the last: see CASES).

The 4K cases are the full-size proof and take minutes. The same sequence
and checks at 720p and 4K on the C++ Verilator harness are in
tests/test_cxx_harness.py; this bench (cocotbext-axi masters, the emulated
AXI BRAM Controller) stays the reference harness.
"""

import pytest

from rtl.flow.simulators import have_simulator
from sim.cosim.rtl_run import run_system

#: (run_system arguments, whether the last frame's output video is checked)
CASES = [
    # Verilator is the fast path: 4 frames of 4K (1 pass-through, 1 capture, 3 tracked),
    # every tracked frame's output video checked
    pytest.param(dict(simulator="verilator", frames=4, width=3840, height=2160,
                      check_coefs=True), True, id="verilator"),
    # Icarus runs this design at about 10 k clocks/s (4 minutes a 4K frame): the same
    # bench at 3840x2160 with fewer frames (1 pass-through, 1 capture, 1 tracked).
    # It ends at the last frame's result instead of streaming the ~1.9 M clocks
    # left of that frame (about 3 minutes, the CI's longest test) only for its
    # output video, which the Verilator case checks: that check is not run here
    # (box_errors None, frame not in video_checked), not passed.
    pytest.param(dict(simulator="icarus", frames=2, width=3840, height=2160,
                      check_coefs=False), False, id="icarus"),
]


@pytest.mark.parametrize("case, video_last", CASES)
def test_system(case, video_last, monkeypatch, record_property):
    if not have_simulator(case["simulator"]):
        pytest.fail(f"simulator {case['simulator']} is not installed (.ci/run installs Icarus)")
    if not video_last:
        monkeypatch.setenv("MOSSE4K_SKIP_LAST_VIDEO", "1")   # read by system_tb.system_track
    name = f"system_{case['simulator']}"
    r = run_system(sequence="reef_haze", name=name, **case)
    assert r["frames"] == case["frames"]
    assert len(r["steps"]) == case["frames"] - 1
    assert r["mismatches"] == 0
    assert not r["coef_mismatches"]
    # the tracked frames (1..) whose output video the bench compared
    checked = list(range(1, case["frames"] if video_last else case["frames"] - 1))
    assert r["video_checked"] == checked
    assert r["box_errors"] == (0 if checked else None)
    if not video_last:
        record_property("video_not_checked", f"frame {case['frames'] - 1} (checked by the "
                        "Verilator case)")
    assert r["stalls"] == 0 and r["sink_errors"] == 0
