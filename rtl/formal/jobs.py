# SPDX-License-Identifier: BSD-2-Clause
"""The formal proofs of the project: a harness, and the SymbiYosys tasks run on it.

Depths: ``prove`` is k-induction with smtbmc (the base case is a BMC of the
same depth); ``cover`` searches a trace of at most that many clocks for each
``Cover``, and fails when one is unreachable (a vacuous harness).
"""

import pathlib
from functools import partial
from dataclasses import dataclass, field

from .axil_job import AxiLiteHarness
from .sby import run_task, write_job
from .stream_jobs import FrontEndHarness, SerializerHarness, SkidHarness

__all__ = ["Job", "JOBS", "run_job", "DEFAULT_WORKDIR"]

DEFAULT_WORKDIR = pathlib.Path("build/formal")


@dataclass(frozen=True)
class Job:
    """A harness factory and its tasks ``{task: (mode, depth)}``."""

    make: object
    tasks: dict = field(default_factory=dict)
    what: str = ""


JOBS = {
    "skid": Job(SkidHarness, {"prove": ("prove", 4), "cover": ("cover", 8)},
                "skid buffer: AXI4-Stream rules on o, no beat lost/duplicated/reordered"),
    "widthconv": Job(SerializerHarness, {"bmc": ("bmc", 12), "cover": ("cover", 10)},
                     "4->1 converter: AXI4-Stream rules on o, each selected lane once, in order"),
    "axil": Job(AxiLiteHarness, {"prove": ("prove", 4), "cover": ("cover", 8)},
                "AXI4-Lite slave: B/R rules, one response per request, after its handshakes"),
    "axil_codes": Job(partial(AxiLiteHarness, codes=True), {"bmc": ("bmc", 12)},
                      "AXI4-Lite slave: BRESP/RRESP (and unmapped RDATA = 0) from the address"),
    "frontend": Job(FrontEndHarness, {"prove": ("prove", 3), "cover": ("cover", 12)},
                    "front end: AXI4-Stream rules on m_axis_video and big"),
}


def run_job(name, *, workdir=DEFAULT_WORKDIR, harness=None, tasks=None, job_name=None):
    """Emit and run the tasks of one job.

    Parameters
    ----------
    name : str
        A key of :data:`JOBS`.
    workdir : path-like
    harness : Harness or None
        Instead of the job's own (the tests pass one around a broken design).
    tasks : sequence of str or None
        A subset of the job's tasks (default all).
    job_name : str or None
        Name of the job's directory (default ``name``).

    Returns
    -------
    list of SbyResult
    """
    job = JOBS[name]
    chosen = {t: job.tasks[t] for t in (tasks or job.tasks)}
    sby = write_job(job.make() if harness is None else harness, job_name or name, workdir,
                    chosen)
    return [run_task(sby, t) for t in chosen]
