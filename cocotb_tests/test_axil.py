# SPDX-License-Identifier: BSD-2-Clause
"""pytest entry: the AXI4-Lite register slave's emitted Verilog under Icarus
and Verilator (cocotbext-axi master), and ``verilator --lint-only -Wall``."""

import os

import pytest

from rtl.flow.simulators import BUILD, emit_verilog, have_simulator, run_cocotb
from rtl.axil_regs import AxiLiteRegs, config_constants

#: Override with MOSSE4K_SEED=<int> to rerun with another seed (the cocotb
#: log and every failure message name the seed of each test).
SEED = int(os.environ.get("MOSSE4K_SEED", "20261213"))
NAME = "axil_regs"

def source():
    constants = config_constants()
    return emit_verilog(AxiLiteRegs(constants=constants), NAME, BUILD / NAME / f"{NAME}.v"), \
        constants


@pytest.mark.parametrize("sim", ["icarus", "verilator"])
def test_axil(sim):
    if not have_simulator(sim):
        pytest.fail(f"simulator {sim} is not installed (.ci/run installs Icarus)")
    src, constants = source()
    print(f"cocotb seed {SEED} (set MOSSE4K_SEED to change)")
    run_cocotb(sources=[src], toplevel=NAME, module="cocotb_tests.axil_tb", simulator=sim,
               build_name=NAME, params={"seed": SEED, "constants": constants})


def test_axil_lint():
    """``-Wall`` with ``make lint``'s waivers: nothing else is reported. The
    unread byte-lane bits of the addresses (AXI4-Lite addresses words; a
    narrower port would stop Vivado inferring the interface) are tied to an
    ``unused_*`` signal in the design."""
    from rtl.flow.build import lint
    src, _ = source()
    ok, counts, text = lint(src, top=NAME)
    assert ok, text
    assert set(counts) <= {"UNUSEDSIGNAL"}, counts
