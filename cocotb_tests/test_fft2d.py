# SPDX-License-Identifier: BSD-2-Clause
"""pytest entry: the 2-D transform's emitted Verilog under Icarus and
Verilator (64x64 and one other size)."""

import pytest

from rtl.flow.simulators import BUILD, emit_verilog, have_simulator, run_cocotb
from cocotb_tests.wrappers import AxisFFT
from rtl.fft.fft2d import FFT2D

CONFIGS = [
    dict(w=64, h=64, width=32, twiddle_width=18, rounding="convergent", seed=21),
    dict(w=32, h=16, width=24, twiddle_width=16, rounding="convergent", seed=22),
]


@pytest.mark.parametrize("sim", ["icarus", "verilator"])
@pytest.mark.parametrize("cfg", CONFIGS, ids=lambda c: f"{c['w']}x{c['h']}")
def test_fft2d(cfg, sim):
    if not have_simulator(sim):
        pytest.fail(f"simulator {sim} is not installed (.ci/run installs Icarus)")
    name = f"fft2d_{cfg['w']}x{cfg['h']}_w{cfg['width']}"
    dut = FFT2D(cfg["w"], cfg["h"], width=cfg["width"], twiddle_width=cfg["twiddle_width"],
                rounding=cfg["rounding"])
    params = dict(cfg, latency=dut.latency, block_period=dut.block_period)
    src = emit_verilog(AxisFFT(dut), "fft2d", BUILD / name / "fft2d.v")
    # Icarus runs 64x64 at ~30 k clocks/s: it takes the random-pattern sweep
    # and the cycle count; Verilator takes every pattern.
    quick = sim == "icarus" and cfg["w"] * cfg["h"] > 1024
    run_cocotb(sources=[src], toplevel="fft2d", module="cocotb_tests.fft2d_tb", simulator=sim,
               build_name=name, params=params,
               test_filter="pattern=1|cycles_per_block" if quick else None)
