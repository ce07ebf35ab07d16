# SPDX-License-Identifier: BSD-2-Clause
"""Build and run cocotb regressions of emitted Verilog.

pytest owns the parameter sweeps; each parameter set gets its own build
directory under ``build/cocotb/<name>/<simulator>``. Parameters reach the
cocotb side through environment variables (``COCOTB_PARAMS``, JSON).
"""

import contextlib
import fcntl
import json
import os
import pathlib
import re

from .build import emit_verilog
from .tools import SIMULATORS, have_simulator, verilator_env, write_if_changed

__all__ = ["ROOT", "BUILD", "emit_verilog", "run_cocotb", "SIMULATORS", "have_simulator",
           "cocotb_params", "build_dir_for"]

ROOT = pathlib.Path(__file__).resolve().parents[2]
BUILD = ROOT / "build" / "cocotb"


@contextlib.contextmanager
def _environ(extra):
    """``os.environ`` with ``extra`` merged in for the ``with`` block only.

    The cocotb runner reads the tools and their variables from
    ``os.environ``; the caller's environment is restored afterwards.
    """
    saved = {k: os.environ.get(k) for k in extra}
    os.environ.update(extra)
    try:
        yield
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


#: gcc level of Verilator's per-cycle code (``OPT_FAST``) in cocotb builds:
#: -O2 streamed the 4K system bench 1.08x faster than verilated.mk's -Os
#: (337 k against 312 k clocks/s, one run each, same machine), at the same
#: build time.
VERILATOR_OPT_FAST = "-O2"


def run_cocotb(*, sources, toplevel, module, simulator, build_name, params=None, testcase=None,
               timing=False, extra_build_args=(), waves=False, seed=None, test_filter=None,
               hdl_parameters=None, test_dir=None):
    """Build and run one cocotb test module on one simulator.

    Parameters
    ----------
    sources : list of path
    toplevel : str
    module : str
        Python module with the ``@cocotb.test()`` functions.
    simulator : "icarus" or "verilator"
    build_name : str
        Unique per parameter set: the build directory.
    params : dict
        Passed to the tests as JSON in ``COCOTB_PARAMS``.
    test_filter : str or None
        Regular expression selecting test names (the slower simulator may
        run a subset).
    test_dir : path or None
        Where the simulation runs (default: the build directory), so several
        runs can share one build.

    Raises
    ------
    AssertionError
        When any cocotb test failed (the results file is parsed).
    """
    if simulator not in SIMULATORS:
        raise ValueError(f"unknown simulator {simulator!r}; known: {SIMULATORS}")
    env = {}
    if simulator == "verilator":
        env = verilator_env()
        # make-variable overrides travel in MAKEFLAGS, as verilator_env's own
        env["MAKEFLAGS"] = f"{env.get('MAKEFLAGS', '')} OPT_FAST={VERILATOR_OPT_FAST}".strip()
    with _environ(env):
        return _build_and_run(sources=sources, toplevel=toplevel, module=module,
                              simulator=simulator, build_name=build_name, params=params,
                              testcase=testcase, timing=timing,
                              extra_build_args=extra_build_args, waves=waves, seed=seed,
                              test_filter=test_filter, hdl_parameters=hdl_parameters,
                              test_dir=test_dir)


def _build_and_run(*, sources, toplevel, module, simulator, build_name, params, testcase, timing,
                   extra_build_args, waves, seed, test_filter, hdl_parameters, test_dir):
    from cocotb_tools.runner import get_runner
    from cocotb_tools.check_results import get_results

    build_dir = build_dir_for(build_name, simulator)
    runner = get_runner(simulator)
    build_args = list(extra_build_args)
    if simulator == "verilator":
        # Verilator's own optimisations; the per-cycle C++ is compiled at
        # VERILATOR_OPT_FAST, the construction code keeps verilated.mk's -O0
        # (gcc otherwise takes minutes to optimise it on designs with many signals).
        build_args += ["-Wno-fatal", "-O3", "--x-assign", "fast", "--x-initial", "fast"]
        # The runner asks for --public-flat-rw, which makes every signal VPI-writable and
        # moves all combinational logic into Verilator's input region, re-evaluated on
        # every eval(): several times slower. The benches touch only the top level's
        # ports, so only those are made public (a generated configuration file).
        build_dir.mkdir(parents=True, exist_ok=True)
        vlt = public_ports_vlt(sources, toplevel, build_dir / "public_ports.vlt")
        build_args += ["--no-public-flat-rw", str(vlt)]
        if timing:
            build_args += ["--timing", "-CFLAGS", "-std=c++20 -fcoroutines"]
    build_dir.mkdir(parents=True, exist_ok=True)
    # one build per directory even when several processes ask for it at once
    with open(build_dir.parent / f".{simulator}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        runner.build(sources=[str(s) for s in sources], hdl_toplevel=toplevel,
                     build_dir=str(build_dir), build_args=build_args, waves=waves,
                     timescale=("1ns", "1ps"), always=False, parameters=hdl_parameters or {})
    extra_env = {"COCOTB_PARAMS": json.dumps(params or {}),
                 "PYTHONPATH": str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", "")}
    results = runner.test(test_module=module, hdl_toplevel=toplevel, build_dir=str(build_dir),
                          test_dir=str(test_dir) if test_dir else None,
                          testcase=testcase, extra_env=extra_env, waves=waves,
                          seed=seed, timescale=("1ns", "1ps"), test_filter=test_filter)
    n_tests, n_fail = get_results(results)
    assert n_tests > 0, f"no cocotb test ran in {module} on {simulator}"
    assert n_fail == 0, f"{n_fail} of {n_tests} cocotb tests failed in {module} on {simulator}"
    return results


_PORT = re.compile(r"\b(?:input|output|inout)\b\s*(?:wire|reg|logic)?\s*(?:signed)?\s*"
                   r"(?:\[[^\]]*\])?\s*([A-Za-z_][A-Za-z0-9_$]*)")


def top_ports(sources, toplevel):
    """Names of the ports of module ``toplevel`` in the Verilog ``sources``.

    Reads one port name after each ``input``/``output``/``inout`` keyword
    in the module's text (the style of our flow's output and our benches).
    """
    for src in sources:
        text = pathlib.Path(src).read_text()
        m = re.search(rf"^\s*module\s+{re.escape(toplevel)}\b(.*?)^\s*endmodule", text,
                      re.S | re.M)
        if m:
            ports = list(dict.fromkeys(_PORT.findall(m.group(1))))
            if not ports:
                raise ValueError(f"module {toplevel} in {src} has no ports")
            return ports
    raise ValueError(f"module {toplevel} is in none of {[str(s) for s in sources]}")


def public_ports_vlt(sources, toplevel, path):
    """A Verilator configuration file making only ``toplevel``'s ports public."""
    lines = ["`verilator_config", *(f'public_flat_rw -module "{toplevel}" -var "{p}"'
                                    for p in top_ports(sources, toplevel))]
    return write_if_changed(path, "\n".join(lines) + "\n")


def build_dir_for(build_name, simulator):
    """Where :func:`run_cocotb` builds and runs ``build_name`` on ``simulator``."""
    return BUILD / build_name / simulator


def cocotb_params():
    """Inside a cocotb test: the parameters given by :func:`run_cocotb`."""
    return json.loads(os.environ.get("COCOTB_PARAMS", "{}"))
