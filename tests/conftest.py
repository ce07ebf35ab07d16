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


#: Tests that run for minutes (full 4K frames through a simulator): started
#: first, so that pytest-xdist overlaps them with everything else instead of
#: leaving one worker busy with them at the end.
LONG = ("cocotb_tests/test_system.py::test_system[icarus]",
        "cocotb_tests/test_system.py::test_system[verilator]",
        "cocotb_tests/test_frontend.py::test_frontend_full_4k_frame")


def pytest_collection_modifyitems(session, config, items):
    rank = {nodeid: i for i, nodeid in enumerate(LONG)}
    items.sort(key=lambda it: rank.get(it.nodeid, len(LONG)))
