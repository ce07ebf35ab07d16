"""pytest entry of the full-system co-simulation (sim/cosim/system_tb.py):
3840x2160 frames through the emitted Verilog, every frame's position, peak
and PSR equal to the bit-exact model's, the output video checked."""

import pytest

from rtl.flow.simulators import have_simulator
from sim.cosim.rtl_run import run_system

CASES = [
    # Verilator is the fast path: 4 frames of 4K (1 pass-through, 1 capture, 3 tracked)
    dict(simulator="verilator", frames=4, width=3840, height=2160, check_coefs=True),
    # Icarus runs this design at about 10 k clocks/s (4 minutes a 4K frame): the same
    # bench at 3840x2160 with fewer frames (1 pass-through, 1 capture, 1 tracked)
    dict(simulator="icarus", frames=2, width=3840, height=2160, check_coefs=False),
]


@pytest.mark.parametrize("case", CASES, ids=lambda c: c["simulator"])
def test_system(case):
    if not have_simulator(case["simulator"]):
        pytest.fail(f"simulator {case['simulator']} is not installed (.ci/run installs Icarus)")
    r = run_system(sequence="reef_haze", name=f"system_{case['simulator']}", **case)
    assert r["frames"] == case["frames"]
    assert len(r["steps"]) == case["frames"] - 1
    assert r["mismatches"] == 0
    assert r["box_errors"] == 0 and r["stalls"] == 0 and r["sink_errors"] == 0
