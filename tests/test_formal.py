# SPDX-License-Identifier: BSD-2-Clause
"""The formal proofs of ``rtl/formal`` (``docs/formal.md``), and broken designs
that they must reject, so that a passing proof is not a vacuous one.

No random stimulus here: the solver explores every input.
"""

import pathlib

import pytest
from amaranth import Signal

from rtl.formal import props, stream_jobs

from rtl.formal.jobs import JOBS, run_job
from rtl.formal.sby import warm_up
from rtl.formal.stream_jobs import SerializerHarness, SkidHarness
from rtl.stream.skid import SkidBuffer
from rtl.stream.widthconv import PixelSerializer


@pytest.fixture(scope="module")
def workdir(tmp_path_factory):
    path = tmp_path_factory.mktemp("formal")
    warm_up(path)
    return path


def _tasks():
    return [(job, task) for job, j in JOBS.items() for task in j.tasks]


@pytest.mark.parametrize("job,task", _tasks(), ids=[f"{j}-{t}" for j, t in _tasks()])
def test_proof(workdir, job, task):
    (r,) = run_job(job, workdir=workdir, tasks=[task])
    assert r.passed, f"{job} {task}: {r.status} after {r.seconds:.1f} s\n{r.log}"


class DropValidSkid(SkidBuffer):
    """Drops ``o.valid`` every other clock while stalled: breaks the AXI4-Stream rule."""

    def elaborate(self, platform):
        m = super().elaborate(platform)
        toggle = Signal()
        m.d.sync += toggle.eq(~toggle)
        with m.If(toggle & self.o.valid & ~self.o.ready):
            m.d.sync += self.o.valid.eq(0)
        return m


class OverwriteSkid(SkidBuffer):
    """Keeps ``i.ready`` high: a beat offered while the skid entry is full
    overwrites it (a lost beat, the handshake rules kept)."""

    def elaborate(self, platform):
        m = super().elaborate(platform)
        m.d.comb += self.i.ready.eq(1)
        return m


class RepeatFirstSerializer(PixelSerializer):
    """Keeps ``o.valid`` up after a pixel flagged ``first`` is taken: that pixel
    is duplicated when no new one follows at once."""

    def elaborate(self, platform):
        m = super().elaborate(platform)
        with m.If(self.o.valid & self.o.ready & self.o.payload.first):
            m.d.sync += self.o.valid.eq(1)
        return m


class EarlyAbortSerializer(PixelSerializer):
    """Pulses ``abort`` the clock after the marker is taken, as the converter
    once did: a pixel in front of the marker may still be waiting in ``o``."""

    def elaborate(self, platform):
        m = super().elaborate(platform)
        m.d.sync += self.abort.eq(self.i.valid & self.i.ready & self.i.payload.abort_prev)
        return m


BROKEN = {
    "skid-drop-valid": ("skid", lambda: SkidHarness(DropValidSkid(98)),
                        "VALID dropped before READY"),
    "skid-overwrite": ("skid", lambda: SkidHarness(OverwriteSkid(98)), None),
    "widthconv-repeat": ("widthconv", lambda: SerializerHarness(RepeatFirstSerializer(8, 8)),
                         None),
    "widthconv-early-abort": ("widthconv",
                              lambda: SerializerHarness(EarlyAbortSerializer(8, 8)),
                              (stream_jobs, "abort before the lanes in front of its marker")),
}


@pytest.mark.parametrize("name", list(BROKEN))
def test_broken_design_fails(workdir, name):
    job, make, message = BROKEN[name]
    task = next(iter(JOBS[job].tasks))       # the job's proof (prove or bmc), not its cover
    (r,) = run_job(job, workdir=workdir, harness=make(), tasks=[task],
                   job_name=f"broken_{name.replace('-', '_')}")
    assert r.status == "FAIL", f"{name}: the proof did not fail ({r.status})\n{r.log}"
    # a counterexample from reset (the base case or BMC), not only a failed induction step
    failed = [ln for ln in r.log.splitlines() if "Assert failed" in ln and "induction" not in ln]
    assert failed, r.log
    if message is not None:
        module, text = message if isinstance(message, tuple) else (props, message)
        where = f"{pathlib.Path(module.__file__).name}:{_line_of(text, module)}"
        assert any(where in ln for ln in failed), r.log


def _line_of(text, module=props):
    """Line of ``module``'s file (``rtl/formal/props.py``) with ``text`` (the
    assertion SymbiYosys names)."""
    lines = pathlib.Path(module.__file__).read_text().splitlines()
    return next(i + 1 for i, ln in enumerate(lines) if text in ln)
