# SPDX-License-Identifier: BSD-2-Clause
"""Shared fixtures: seeded generators whose seed is reported on failure."""

import numpy as np
import pytest

SEED = 20261213


@pytest.fixture
def rng(request):
    """A numpy Generator seeded from the test's name, so each test is
    reproducible on its own; the seed is attached to the failure report."""
    seed = (SEED + sum(map(ord, request.node.nodeid))) % (2 ** 32)
    request.node.user_properties.append(("seed", seed))
    return np.random.default_rng(seed)


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    outcome = yield
    rep = outcome.get_result()
    if rep.failed:
        seeds = [v for k, v in item.user_properties if k == "seed"]
        if seeds:
            rep.sections.append(("random seed", f"seed = {seeds[0]}"))


#: Tests that run for minutes (full 4K frames through a simulator), longest
#: first. ``make test`` runs pytest-xdist with ``--maxschedchunk 1``, which
#: hands each worker two consecutive tests to start with and then one at a
#: time: the order below puts the longest alone at the head of the first
#: worker and the next at the head of the second, so that they overlap
#: everything else instead of queueing behind each other.
LONG = ("cocotb_tests/test_system.py::test_system[icarus]",
        "cocotb_tests/test_system.py::test_system[verilator]")
#: The test paired with the longest at the head of the first worker: it runs
#: after the Icarus case on that worker, so it should take a second, not
#: the first collected test's ten (Icarus's own AXI4-Lite regression).
QUICK_PARTNER = "tests/test_spdx.py"


def pytest_collection_modifyitems(session, config, items):
    by_id = {it.nodeid: it for it in items}
    for n in LONG:
        if n in by_id:
            by_id[n].add_marker(pytest.mark.long)
    long = [by_id[n] for n in LONG if n in by_id]
    rest = [it for it in items if it.nodeid not in LONG]
    if len(long) == len(LONG) and rest:
        quick = next((it for it in rest if it.nodeid.startswith(QUICK_PARTNER)), rest[0])
        rest.remove(quick)
        items[:] = [long[0], quick, *long[1:], *rest]


def _group(nodeid):
    """A test's group for the time report: its file, with the parameters of
    the long tests kept apart (each is a group of its own)."""
    return nodeid if nodeid in LONG else nodeid.split("::")[0]


def pytest_terminal_summary(terminalreporter, exitstatus, config):
    """Time per test group (setup, call and teardown summed, over all
    workers), longest first, with the share of the whole: where ``make
    test``'s time goes, printed on every run."""
    total = {}
    for reports in terminalreporter.stats.values():
        for rep in reports:
            if getattr(rep, "when", None) in ("setup", "call", "teardown"):
                g = _group(rep.nodeid)
                total[g] = total.get(g, 0.0) + rep.duration
    if not total:
        return
    whole = sum(total.values())
    terminalreporter.write_sep("-", f"test time per group: {whole:.0f} s summed over workers")
    for g, t in sorted(total.items(), key=lambda kv: -kv[1])[:25]:
        terminalreporter.write_line(f"{t:8.1f} s  {100 * t / whole:5.1f} %  {g}")


@pytest.fixture(scope="session")
def cxx_library():
    """The C++ harness (sim/cosim/cxx_sim.py) built without profile-guided
    optimisation: the tests' runs are short, and the PGO build (two compiles
    and a training run) costs more CPU than it saves them; ``make sim``,
    ``make bench`` and ``make eval`` use the PGO build."""
    from sim.cosim.cxx_sim import load_library
    return load_library(pgo=False)
