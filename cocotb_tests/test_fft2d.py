# SPDX-License-Identifier: BSD-2-Clause
"""pytest entry: the 2-D transform's emitted Verilog under Verilator (64x64
and one other size) and Icarus (the smaller size: the same Verilog, the
other simulator's semantics, without waiting minutes on a 64x64 sweep that
Verilator already runs in full)."""

import pytest

from rtl.flow.simulators import BUILD, emit_verilog, have_simulator, run_cocotb
from cocotb_tests.wrappers import AxisFFT
from rtl.fft.fft2d import FFT2D

CONFIGS = [
    dict(w=64, h=64, width=32, twiddle_width=18, rounding="convergent", seed=21),
    dict(w=32, h=16, width=24, twiddle_width=16, rounding="convergent", seed=22),
]


CASES = [pytest.param(cfg, sim, id=f"{cfg['w']}x{cfg['h']}-{sim}")
         for cfg in CONFIGS for sim in ("icarus", "verilator")
         if sim == "verilator" or cfg["w"] * cfg["h"] <= 1024]


@pytest.mark.parametrize("cfg, sim", CASES)
def test_fft2d(cfg, sim):
    if not have_simulator(sim):
        pytest.fail(f"simulator {sim} is not installed (.ci/run installs Icarus)")
    name = f"fft2d_{cfg['w']}x{cfg['h']}_w{cfg['width']}"
    dut = FFT2D(cfg["w"], cfg["h"], width=cfg["width"], twiddle_width=cfg["twiddle_width"],
                rounding=cfg["rounding"])
    params = dict(cfg, latency=dut.latency, block_period=dut.block_period)
    src = emit_verilog(AxisFFT(dut), "fft2d", BUILD / name / "fft2d.v")
    run_cocotb(sources=[src], toplevel="fft2d", module="cocotb_tests.fft2d_tb", simulator=sim,
               build_name=name, params=params)
