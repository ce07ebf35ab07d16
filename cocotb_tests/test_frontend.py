# SPDX-License-Identifier: BSD-2-Clause
"""pytest entry: the video front end's emitted Verilog under Verilator, one
build per parameter set, and under Icarus for the first set (the other
simulator's semantics on the same flow; the larger sets would only repeat
on Icarus, minutes slower, what Verilator shows). Full-rate 3840x2160
frames through the whole design (no blanking, tready never falls, output
equal to input, a patch captured) are in tests/test_cxx_harness.py."""


import pytest

from rtl.flow.simulators import BUILD, emit_verilog, have_simulator, run_cocotb
from rtl.stream.frontend import VideoFrontEnd

CONFIGS = [
    # lines of 200 and 320 pixels are >= 8W: the FIFO never back-pressures
    dict(name="w16", max_width=512, max_height=200, win_w=16, win_h=16, seed=31,
         sizes=[[64, 16], [200, 24], [320, 180]]),
    # non-square window; 64-pixel lines are exactly 8W
    dict(name="w8x16", max_width=256, max_height=64, win_w=8, win_h=16, seed=32,
         sizes=[[64, 16], [200, 24], [128, 40]]),
    # the 4K build: small frames are narrower than the big window (128x128),
    # so the FIFO fills and back-pressures the video
    dict(name="w64", max_width=4096, max_height=2160, win_w=64, win_h=64, seed=33,
         sizes=[[64, 16], [200, 24], [256, 64]]),
]


def build(cfg, where):
    """Emit the configuration's Verilog into ``build/cocotb/<name>/<where>/``
    (one copy per simulator: parallel workers never write a file another
    one is compiling)."""
    core = VideoFrontEnd(max_width=cfg["max_width"], max_height=cfg["max_height"],
                         win_w=cfg["win_w"], win_h=cfg["win_h"])
    name = f"frontend_{cfg['name']}"
    params = dict(cfg, latency=core.latency, big_latency=core.big_latency,
                  fifo_depth=core.fifo_depth)
    src = emit_verilog(core, "frontend", BUILD / name / where / "frontend.v")
    return name, src, params


def run(cfg, sim, **extra):
    """Build (once per configuration and simulator) and run the bench."""
    if not have_simulator(sim):
        pytest.fail(f"simulator {sim} is not installed (.ci/run installs Icarus)")
    name, src, params = build(cfg, sim)
    params.update(extra, sim=sim)
    try:
        run_cocotb(sources=[src], toplevel="frontend", module="cocotb_tests.frontend_tb",
                   simulator=sim, build_name=name, params=params)
    except AssertionError as e:
        raise AssertionError(f"{e} (seed {cfg['seed']}; the cocotb log names the failing "
                             f"test and its derived seed)") from e


@pytest.mark.parametrize("cfg, sim", [pytest.param(CONFIGS[0], "icarus", id="w16-icarus")] + [
    pytest.param(cfg, "verilator", id=f"{cfg['name']}-verilator") for cfg in CONFIGS])
def test_frontend(cfg, sim):
    run(cfg, sim)


@pytest.mark.parametrize("cfg", [CONFIGS[0], CONFIGS[2]], ids=lambda c: c["name"])
def test_verilator_lint(cfg):
    """``verilator --lint-only -Wall`` as ``make lint`` runs it, with the same
    waivers (generated ``$`` nets only): the front end alone is clean too."""
    from rtl.flow.build import lint
    if not have_simulator("verilator"):
        pytest.fail("verilator is not installed")
    _, src, _ = build(cfg, "lint")
    ok, counts, text = lint(src, top="frontend")
    assert ok, text
    assert set(counts) <= {"UNUSEDSIGNAL"}, counts
