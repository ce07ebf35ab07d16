"""pytest entry: the AXI4-Lite register slave's emitted Verilog under Icarus
and Verilator (cocotbext-axi master), and ``verilator --lint-only -Wall``."""

import os
import re
import subprocess

import pytest

from cocotb_tests.harness import BUILD, emit_verilog, have_simulator, run_cocotb, verilator_env
from rtl.axil_regs import AxiLiteRegs, config_constants

#: Override with MOSSE4K_SEED=<int> to rerun with another seed (the cocotb
#: log and every failure message name the seed of each test).
SEED = int(os.environ.get("MOSSE4K_SEED", "20261213"))
NAME = "axil_regs"

#: Warnings of ``-Wall`` that stay, by design. PROCASSINIT is disabled
#: outright: Amaranth declares every flop with its initial value
#: (``reg x = 1'h0;``) and also resets it in the clocked process.
EXPECTED_LINT = {
    # AXI4-Lite addresses words; the byte lanes come from WSTRB, so the low
    # two address bits are unused (a narrower port would stop Vivado from
    # inferring the interface with the window's address width)
    ("UNUSEDSIGNAL", "s_axi_ctrl_araddr'[1:0]"),
    ("UNUSEDSIGNAL", "s_axi_ctrl_awaddr'[1:0]"),
}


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
    src, _ = source()
    env = dict(os.environ)
    env.update(verilator_env())
    r = subprocess.run(["verilator", "--lint-only", "-Wall", "-Wno-PROCASSINIT",
                        "--top-module", NAME, str(src)],
                       env=env, capture_output=True, text=True, timeout=120)
    found = set()
    for m in re.finditer(r"%Warning-(\w+): [^:]+:\d+:\d+: (.*)", r.stderr):
        rule, text = m.groups()
        sig = re.search(r"'(\w+)'(\[\d+:\d+\])?", text)
        found.add((rule, sig.group(1) + "'" + (sig.group(2) or "") if sig else text))
    assert "%Error" not in r.stderr.replace("%Error: Exiting due to", ""), r.stderr
    assert found == EXPECTED_LINT, r.stderr
