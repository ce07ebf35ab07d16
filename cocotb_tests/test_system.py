# SPDX-License-Identifier: BSD-2-Clause
"""pytest entry of the full-system co-simulation (sim/cosim/system_tb.py):
frames through the emitted Verilog, the PS side run by the PS driver's own
sequences (sw_ps.driver over AXI), every frame's position, peak and PSR equal
to the bit-exact model's, the output video checked.

The 4K cases are the full-size proof and take minutes. The same sequence
and checks at 720p and 4K on the C++ Verilator harness are in
tests/test_cxx_harness.py; this bench (cocotbext-axi masters, the emulated
AXI BRAM Controller) stays the reference harness.
"""

import pytest

from rtl.flow.simulators import have_simulator
from sim.cosim.rtl_run import run_system

CASES = [
    # Verilator is the fast path: 4 frames of 4K (1 pass-through, 1 capture, 3 tracked)
    pytest.param(dict(simulator="verilator", frames=4, width=3840, height=2160,
                      check_coefs=True), id="verilator"),
    # Icarus runs this design at about 10 k clocks/s (4 minutes a 4K frame): the same
    # bench at 3840x2160 with fewer frames (1 pass-through, 1 capture, 1 tracked)
    pytest.param(dict(simulator="icarus", frames=2, width=3840, height=2160,
                      check_coefs=False), id="icarus"),
]


@pytest.mark.parametrize("case", CASES)
def test_system(case):
    if not have_simulator(case["simulator"]):
        pytest.fail(f"simulator {case['simulator']} is not installed (.ci/run installs Icarus)")
    name = f"system_{case['simulator']}"
    r = run_system(sequence="reef_haze", name=name, **case)
    assert r["frames"] == case["frames"]
    assert len(r["steps"]) == case["frames"] - 1
    assert r["mismatches"] == 0
    assert not r["coef_mismatches"]
    assert r["box_errors"] == 0 and r["stalls"] == 0 and r["sink_errors"] == 0
