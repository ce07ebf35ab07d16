# SPDX-License-Identifier: BSD-2-Clause
"""Running the trackers: one sequence in lockstep (:func:`evaluate_sequence`),
many in worker processes, and the whole evaluation or only the RTL check."""

import datetime
import math
import multiprocessing as mp
import os
import platform
import queue as queue_mod
import time
import traceback

import cv2
import numpy as np

from ..otb import SequenceError
from .adapters import ModelAdapter
from .aggregate import aggregate
from .protocol import RTL_NAME, RTL_REFERENCE
from .registry import EvalOptions, build_tracker, check_tracker, sweep_name
from .rtlcheck import put_rtl, rtl_results

__all__ = ["evaluate_sequence", "run_evaluation", "run_rtl_check", "merge_rtl_check"]


class _Views:
    """The frame in each form some tracker wants, made once per frame."""

    def __init__(self, rgb):
        self.rgb = rgb
        self._cache = {}

    def get(self, adapter):
        """The frame as ``adapter`` takes it, converted once per form."""
        key = adapter.input_key
        if key not in self._cache:
            self._cache[key] = adapter.prepare(self.rgb)
        return self._cache[key]


_MAX_UPDATE_ERRORS = 3


class _Run:
    """One tracker on one sequence: boxes, failures, time."""

    def __init__(self, name, adapter=None, error=None):
        self.name = name
        self.adapter = adapter
        self.dead = adapter is None
        self.boxes = []
        self.failures = 0
        self.seconds = 0.0
        self.init_seconds = 0.0
        self.errors = [error] if error else []
        self.update_errors = 0
        self.resolution = None
        self.scale = adapter.scale if adapter is not None else 1.0

    def start(self, views, box):
        """Initialise on frame 1; an init error kills the run, not the sequence."""
        self.boxes.append(tuple(float(v) for v in box))
        if self.dead:
            return
        ad = self.adapter
        img = views.get(ad)
        nbox = ad.begin(views.rgb.shape, img.shape, box)
        self.resolution = f"{img.shape[1]}x{img.shape[0]}"
        t0 = time.perf_counter()
        try:
            ad.init_native(img, nbox)
        except Exception as e:
            self.dead = True
            self.errors.append(f"{self.name}: init failed: {type(e).__name__}: {e}")
        self.init_seconds = time.perf_counter() - t0
        self.seconds += self.init_seconds

    def step(self, views, k):
        """Track frame ``k``; a failure keeps the last box and counts."""
        last = self.boxes[-1]
        if self.dead:
            self.boxes.append(last)
            self.failures += 1
            return
        ad = self.adapter
        img = views.get(ad)
        t0 = time.perf_counter()
        try:
            ok, nb = ad.update_native(img)
        except Exception as e:
            ok, nb = False, None
            self.update_errors += 1
            if self.update_errors <= _MAX_UPDATE_ERRORS:
                self.errors.append(f"{self.name}: update failed on frame {k + 1}: "
                                   f"{type(e).__name__}: {e}")
            if ad.fatal_errors:
                self.dead = True
                self.errors.append(f"{self.name}: stopped after the failure on frame {k + 1} "
                                   f"(later frames keep the last box)")
        self.seconds += time.perf_counter() - t0
        box = None
        if ok:
            box = ad.to_frame(nb)
            if not (all(math.isfinite(v) for v in box) and box[2] > 0 and box[3] > 0):
                box = None
        if box is None:
            self.boxes.append(last)
            self.failures += 1
        else:
            self.boxes.append(box)

    def close(self):
        """Close the tracker (the RTL's co-simulation process); errors are
        recorded, not raised."""
        if self.adapter is None:
            return
        try:
            self.adapter.close()
        except Exception as e:
            self.errors.append(f"{self.name}: close failed: {type(e).__name__}: {e}")

    def result(self):
        """The run's entry for :func:`evaluate_sequence`'s ``trackers``."""
        d = dict(boxes=[list(b) for b in self.boxes], failures=self.failures,
                 seconds=self.seconds, init_seconds=self.init_seconds,
                 resolution=self.resolution, scale=self.scale, errors=self.errors)
        if self.update_errors > _MAX_UPDATE_ERRORS:
            d["errors"] = self.errors + [f"{self.name}: {self.update_errors} update errors in "
                                         f"all"]
        if self.adapter is not None:
            d.update(self.adapter.extras())
        return d


def evaluate_sequence(spec, tracker_names, opts=None, progress=None, raw=False):
    """Run every tracker over one sequence in lockstep; every tracker is
    closed at the end, also when the sequence or a tracker fails.

    Parameters
    ----------
    spec : SourceSpec
    tracker_names : list of str
    opts : EvalOptions
    progress : callable or None
        Called with a frame count as frames complete.
    raw : bool
        Our trackers also report ``steps`` (raw PSR, update flag, cycles per
        tracked frame; the RTL check).

    Returns
    -------
    dict
        ``name``, ``group``, ``source``, ``errors`` (list of str) and, when
        the sequence could be read to the end, ``frames``, ``size``,
        ``attributes``, ``ground_truth`` and ``trackers`` (per tracker:
        ``boxes``, ``failures``, ``seconds``, ``resolution``, ...). A
        sequence that fails to load or to read mid-way has no ``trackers``.
    """
    opts = opts or EvalOptions()
    progress = progress or (lambda n: None)
    out = dict(name=spec.name, group=spec.group, source=spec.describe(), errors=[])
    expected = spec.expected_frames()
    t_wall = time.perf_counter()
    try:
        seq = spec.open()
        n = len(seq)
        gt = np.asarray(seq.boxes(), dtype=np.float64)
        out.update(frames=n, size=list(seq.size), attributes=list(seq.attributes),
                   warnings=list(getattr(seq, "warnings", ())))
        if hasattr(seq, "occlusion_fractions"):
            out["occlusion"] = seq.occlusion_fractions()
        frame = seq.frame(0)
    except SequenceError as e:
        out["errors"].append(str(e))
        progress(expected)
        return out
    runs = {}
    try:
        for name in tracker_names:
            try:
                runs[name] = _Run(name, build_tracker(name, opts))
            except Exception as e:
                runs[name] = _Run(name, error=f"{name}: {type(e).__name__}: {e}")
            if raw and isinstance(runs[name].adapter, ModelAdapter):
                runs[name].adapter.raw = True
        views = _Views(frame)
        for run in runs.values():
            run.start(views, seq.box(0))
        progress(1)
        for k in range(1, n):
            try:
                frame = seq.frame(k)
            except SequenceError as e:
                out["errors"].append(f"{e} (frame {k + 1} of {n}; the sequence is not scored)")
                progress(max(0, expected - k))
                return out
            views = _Views(frame)
            for run in runs.values():
                run.step(views, k)
            progress(1)
    finally:
        for run in runs.values():
            run.close()
    if expected > n:
        progress(expected - n)
    out["ground_truth"] = gt.tolist()
    out["trackers"] = {name: run.result() for name, run in runs.items()}
    out["wall_s"] = time.perf_counter() - t_wall
    return out


# -- worker processes --------------------------------------------------------

_QUEUE = None


def _worker_init(q, cv_threads):
    global _QUEUE
    _QUEUE = q
    if cv_threads:
        cv2.setNumThreads(int(cv_threads))


def _worker(spec, names, opts, raw=False):
    def progress(n):
        if n:
            _QUEUE.put(n)
    try:
        return evaluate_sequence(spec, names, opts, progress, raw)
    except Exception as e:      # a bug must not take the other sequences down
        return dict(name=spec.name, group=spec.group, source=spec.describe(),
                    errors=[f"sequence {spec.name}: internal error {type(e).__name__}: {e}\n"
                            f"{traceback.format_exc()}"])


def _run_all(specs, names, opts, jobs, progress, rtl=()):
    """Every spec with ``names``, and every ``rtl`` spec (the RTL check) with
    the RTL and its reference; returns the outputs, ``specs`` then ``rtl``."""
    from tqdm import tqdm
    tasks = [(s, list(names), False) for s in specs] + \
        [(s, [RTL_REFERENCE, RTL_NAME], True) for s in rtl]
    total = sum(t[0].expected_frames() for t in tasks)
    bar = tqdm(total=total, unit="frame", desc="eval", disable=not progress, smoothing=0.05)
    # Expensive sequences first, so the last job to finish is a short one.
    order = sorted(range(len(tasks)), key=lambda i: -_cost(tasks[i][0], tasks[i][2]))
    out = [None] * len(tasks)
    try:
        if jobs <= 1 or len(tasks) <= 1:
            for i in order:
                bar.set_postfix_str(tasks[i][0].name)
                out[i] = evaluate_sequence(*tasks[i][:2], opts, bar.update, tasks[i][2])
        else:
            # spawn, not fork: OpenCV's thread pool does not survive a fork.
            ctx = mp.get_context("spawn")
            q = ctx.Queue()
            with ctx.Pool(min(jobs, len(tasks)), initializer=_worker_init,
                          initargs=(q, opts.cv_threads)) as pool:
                pending = {i: pool.apply_async(_worker, (tasks[i][0], tasks[i][1], opts,
                                                         tasks[i][2])) for i in order}
                while pending:
                    try:
                        bar.update(q.get(timeout=0.2))
                    except queue_mod.Empty:
                        pass
                    for i in [i for i, r in pending.items() if r.ready()]:
                        out[i] = pending.pop(i).get()
                        bar.set_postfix_str(tasks[i][0].name)
                while True:
                    try:
                        bar.update(q.get_nowait())
                    except queue_mod.Empty:
                        break
    finally:
        bar.close()
    return out


def _cost(spec, rtl=False):
    """Rough cost of a task, to start the expensive ones first."""
    if rtl:     # a co-simulation: longer than any sequence of the models
        w, h = (spec.config.width, spec.config.height) if spec.kind == "synthetic" else (1, 1)
        return 1e9 + spec.expected_frames() * w * h
    if spec.kind == "synthetic":
        n = spec.expected_frames()
        return n * spec.config.width * spec.config.height / 1e5 + n
    return spec.expected_frames()



def _loadavg():
    """1-minute load average (None where the OS has none): FPS figures of a
    run on a busy machine are low, and the page says so."""
    try:
        return round(os.getloadavg()[0], 2)
    except (AttributeError, OSError):
        return None


def run_evaluation(specs, tracker_names, opts=None, jobs=1, sweep=(), progress=True,
                   rtl_specs=(), rtl_errors=()):
    """Evaluate ``tracker_names`` on ``specs``; returns the results dict.

    Trackers that cannot run here (:class:`TrackerUnavailable`) are recorded
    with their error and the others run. ``sweep`` (pairs ``(threshold,
    hold)``) adds ``mosse4k-hw@psr=T[+hold]`` runs, reported under
    ``psr_sweep`` together with ``mosse4k-hw`` and ``mosse4k-hw-nogate``.
    ``mosse4k-rtl`` runs on ``rtl_specs`` only (the RTL check), together
    with ``mosse4k-hw``; ``rtl_errors`` are RTL check sequences that could
    not be resolved (recorded).
    """
    opts = opts or EvalOptions()
    unavailable = {}
    for name in tracker_names:
        why = check_tracker(name, opts)
        if why:
            unavailable[name] = why
    run_names = [n for n in tracker_names if n not in unavailable and n != RTL_NAME]
    rtl_run = list(rtl_specs) if RTL_NAME in tracker_names and RTL_NAME not in unavailable \
        else []
    sweep = sorted(set((float(t), bool(h)) for t, h in sweep))
    run_names += [sweep_name(t, h) for t, h in sweep]
    load0 = _loadavg()
    t0 = time.perf_counter()
    if run_names:
        outputs = _run_all(specs, run_names, opts, jobs, progress, rtl_run)
    else:
        outputs = [evaluate_sequence(s, [], opts) for s in specs] + (
            _run_all([], [], opts, jobs, progress, rtl_run) if rtl_run else [])
    outputs, rtl_outputs = outputs[:len(specs)], outputs[len(specs):]
    rtl_outputs += [_unresolved(e) for e in rtl_errors]
    wall = time.perf_counter() - t0
    extra = dict(run=dict(
        date=datetime.datetime.now().astimezone().isoformat(timespec="seconds"),
        wall_s=wall, jobs=jobs, cv_threads=opts.cv_threads, cpu_count=os.cpu_count(),
        loadavg=dict(start=load0, end=_loadavg()),
        python=platform.python_version(), numpy=np.__version__, opencv=cv2.__version__,
        machine=platform.machine(), psr_threshold=opts.psr_threshold,
        coast_threshold=opts.coast_threshold, scale_step=opts.scale_step,
        scale_margin=opts.scale_margin,
        rtl_status=check_tracker("mosse4k-rtl", opts) or "available",
        nanotrack_dir=opts.nanotrack_dir, scales=dict(opts.scales)))
    return aggregate(outputs, tracker_names, unavailable, sweep, opts, extra, rtl_outputs,
                     [s.name for s in rtl_specs] + [e[0] for e in rtl_errors])


def _unresolved(item):
    """The output of an RTL check sequence that names no known sequence."""
    name, why = item
    return dict(name=name, group="rtl", source=dict(kind="unknown", request=name),
                errors=[f"sequence {name}: {why}"])


def run_rtl_check(rtl_specs, opts=None, jobs=1, progress=True, rtl_errors=(),
                  main_trackers=None):
    """Only the RTL check: ``(entry, check)`` as :func:`rtl_results` gives
    them, plus the wall time under ``check["wall_s"]``."""
    opts = opts or EvalOptions()
    why = check_tracker(RTL_NAME, opts)
    load0 = _loadavg()
    t0 = time.perf_counter()
    outputs = [] if why else _run_all([], [], opts, jobs, progress, list(rtl_specs))
    outputs += [_unresolved(e) for e in rtl_errors]
    entry, check = rtl_results(outputs, why, [s.name for s in rtl_specs] +
                               [e[0] for e in rtl_errors], opts, main_trackers)
    check.update(wall_s=time.perf_counter() - t0, jobs=jobs,
                 loadavg=dict(start=load0, end=_loadavg()))
    return entry, check


def merge_rtl_check(results, entry, check, argv=None):
    """``results`` (a loaded results.json) with the RTL check replaced by
    ``entry`` / ``check`` (from :func:`run_rtl_check`); modified in place and
    returned."""
    put_rtl(results, entry, check)
    check["merged"] = dict(
        date=datetime.datetime.now().astimezone().isoformat(timespec="seconds"),
        argv=list(argv) if argv is not None else None)
    return results


