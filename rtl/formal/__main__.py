# SPDX-License-Identifier: BSD-2-Clause
"""``python -m rtl.formal`` (``make formal``): run every proof, print a table
with each task's status and wall-clock time, exit non-zero if one fails."""

import argparse
import sys
import time

from .jobs import DEFAULT_WORKDIR, JOBS, run_job
from .sby import warm_up


def main(argv=None):
    """Run the jobs named (default all) and print their results."""
    ap = argparse.ArgumentParser(prog="python -m rtl.formal", description=__doc__)
    ap.add_argument("jobs", nargs="*", help=f"jobs to run (default: all of {', '.join(JOBS)})")
    ap.add_argument("--out", default=str(DEFAULT_WORKDIR), help="work dir (default %(default)s)")
    args = ap.parse_args(argv)
    unknown = [j for j in args.jobs if j not in JOBS]
    if unknown:
        ap.error(f"unknown jobs {unknown}; known: {', '.join(JOBS)}")
    warm_up(args.out)
    failed = 0
    start = time.monotonic()
    print(f"{'job':<12} {'task':<7} {'mode':<6} {'depth':>5} {'status':<8} {'seconds':>8}")
    for name in args.jobs or JOBS:
        for r in run_job(name, workdir=args.out):
            mode, depth = JOBS[name].tasks[r.task]
            print(f"{name:<12} {r.task:<7} {mode:<6} {depth:>5} {r.status:<8} {r.seconds:>8.1f}",
                  flush=True)
            if not r.passed:
                failed += 1
                print(r.log, file=sys.stderr)
    print(f"total {time.monotonic() - start:.1f} s, {failed} failed")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
