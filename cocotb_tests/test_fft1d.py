# SPDX-License-Identifier: BSD-2-Clause
"""pytest entry: the R2^2SDF core's emitted Verilog under Icarus and
Verilator, one build per parameter set."""

import pytest

from rtl.flow.simulators import BUILD, emit_verilog, have_simulator, run_cocotb
from cocotb_tests.wrappers import AxisFFT
from rtl.fft.r22sdf import R22SDF

CONFIGS = [
    dict(n=64, width=32, twiddle_width=18, rounding="half_up", scaling=[1] * 6, seed=11),
    dict(n=16, width=24, twiddle_width=16, rounding="convergent", scaling=[1, 1, 0, 1], seed=12),
    dict(n=128, width=18, twiddle_width=18, rounding="trunc", scaling=[1] * 7, seed=13),
]


# Verilator runs every configuration; Icarus (the other simulator's semantics on
# the same flow) the smallest, whose sweep covers the same constructs
CASES = [pytest.param(cfg, sim, id=f"n{cfg['n']}w{cfg['width']}-{sim}")
         for cfg in CONFIGS for sim in ("icarus", "verilator")
         if sim == "verilator" or cfg["n"] == min(c["n"] for c in CONFIGS)]


@pytest.mark.parametrize("cfg, sim", CASES)
def test_fft1d(cfg, sim):
    if not have_simulator(sim):
        pytest.fail(f"simulator {sim} is not installed (.ci/run installs Icarus)")
    name = f"fft1d_n{cfg['n']}_w{cfg['width']}"
    core = R22SDF(cfg["n"], width=cfg["width"], twiddle_width=cfg["twiddle_width"],
                  scaling=tuple(cfg["scaling"]), rounding=cfg["rounding"])
    params = dict(cfg, latency=core.latency)
    src = emit_verilog(AxisFFT(core), "fft1d", BUILD / name / "fft1d.v")
    run_cocotb(sources=[src], toplevel="fft1d", module="cocotb_tests.fft1d_tb", simulator=sim,
               build_name=name, params=params)
