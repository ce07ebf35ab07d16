# SPDX-License-Identifier: BSD-2-Clause
"""``python -m sim.fuzz``: run fuzz programs on the emitted design, print the figures.

Program ``i`` of a run is the one of seed ``--seed + i``
(:func:`sim.fuzz.program.generate`; seeds ``s`` with ``s % 500 == 499`` get
1280x720 frames). A failing program prints its seed, its failures and its
op list; ``--seed N --programs 1`` (with the same ``--budget``) replays it.
``--directed`` runs the directed programs of :mod:`sim.fuzz.directed`
first. ``--json`` writes every program's figures and the totals.
"""

import argparse
import json
import pathlib
import sys
import time

from .directed import DIRECTED, directed_program
from .program import generate
from .session import CATEGORIES, run_program

#: Seeds with 1280x720 frames: ``seed % BIG_EVERY == BIG_EVERY - 1``.
BIG_EVERY = 500
_SUMS = ("ops", "frames", "clocks", "issued", "answered", "cancelled", "hangs", "wrapped", "lost",
         "changed", "model_mismatches", "lost_at_reset", "box_frames", "bram_checked")


def program_for(seed, budget):
    """The program of ``seed`` as the CLI runs it."""
    return generate(seed, big=seed % BIG_EVERY == BIG_EVERY - 1, budget=budget)


def _replay(seed, budget):
    return f"python -m sim.fuzz --seed {seed} --programs 1 --budget {budget}"


def _report(res, prog, budget, expect_bad=None):
    """Print one failed program: its seed, failures and op list."""
    print(f"FAIL {res['name']} (seed {res['seed']}): replay with "
          f"`{_replay(res['seed'], budget)}`" if not expect_bad else
          f"FAIL directed {res['name']}", flush=True)
    for f in res["failures"][:12]:
        print(f"  [{f['category']}] {f['message']}")
    for b in expect_bad or []:
        print(f"  [directed] {b}")
    print(prog.describe(), flush=True)


def totals(results, wall):
    """The figures of a run (a dict)."""
    t = {k: sum(r[k] for r in results) for k in _SUMS}
    t.update(programs=len(results), wall_s=wall,
             clocks_per_s=t["clocks"] / wall if wall else 0.0,
             s_per_program=wall / len(results) if results else 0.0,
             failed=[r["name"] for r in results if r["failures"] or r.get("directed_bad")],
             by_category={k: sum(r["by_category"][k] for r in results) for k in CATEGORIES})
    seen = {}
    for r in results:
        for k, v in r["seen"].items():
            seen[k] = seen.get(k, 0) + v
    t["seen"] = dict(sorted(seen.items()))
    return t


def print_figures(t, seeds):
    print(f"\nfuzz figures ({seeds})")
    rows = [
        ("programs run", t["programs"]), ("ops", t["ops"]), ("frames", t["frames"]),
        ("simulated clocks", f"{t['clocks']:,}"),
        ("commands issued / answered / cancelled", f"{t['issued']} / {t['answered']} / "
                                                   f"{t['cancelled']}"),
        ("hangs", t["hangs"]), ("wrapped coordinates", t["wrapped"]),
        ("lost beats / changed beats", f"{t['lost']} / {t['changed']}"),
        ("beats lost to aresetn (documented, at most 5 each)", t["lost_at_reset"]),
        ("frames with a box checked", t["box_frames"]),
        ("PS BRAM writes checked", t["bram_checked"]),
        ("answers and flags seen during the programs",
         ", ".join(f"{k} {v}" for k, v in t["seen"].items())),
        ("model mismatches after re-initialisation", t["model_mismatches"]),
        ("failures by category", ", ".join(f"{k} {v}" for k, v in t["by_category"].items())),
        ("wall time", f"{t['wall_s']:.1f} s ({t['s_per_program']:.2f} s a program)"),
        ("clocks/s (wall)", f"{t['clocks_per_s']:,.0f}"),
        ("failed programs", ", ".join(t["failed"]) or "none"),
    ]
    w = max(len(k) for k, _ in rows)
    for k, v in rows:
        print(f"  {k:<{w}}  {v}")


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m sim.fuzz", description=__doc__.split("\n")[0])
    ap.add_argument("--seed", type=int, default=1, help="seed of the first program")
    ap.add_argument("--programs", type=int, default=20, help="how many programs")
    ap.add_argument("--budget", type=int, default=1_200_000,
                    help="nominal clocks of a program's random video")
    ap.add_argument("--directed", action="store_true", help="run the directed programs too")
    ap.add_argument("--json", type=pathlib.Path, help="write the figures here")
    ap.add_argument("--progress", type=int, default=50, help="a line every N programs (0: off)")
    a = ap.parse_args(argv)
    from sim.cosim.cxx_sim import load_library
    lib = load_library(quiet=False)
    t0 = time.perf_counter()
    results = []
    if a.directed:
        for name in DIRECTED:
            prog, expect = directed_program(name)
            r = run_program(prog, lib, inspect=expect)
            r["directed_bad"] = r.pop("inspect")
            results.append(r)
            if r["failures"] or r["directed_bad"]:
                _report(r, prog, a.budget, r["directed_bad"] or ["(generic invariants)"])
    for i in range(a.programs):
        seed = a.seed + i
        prog = program_for(seed, a.budget)
        r = run_program(prog, lib)
        r.pop("inspect")
        results.append(r)
        if r["failures"]:
            _report(r, prog, a.budget)
        if a.progress and (i + 1) % a.progress == 0:
            el = time.perf_counter() - t0
            print(f"{i + 1}/{a.programs} programs, {el:.0f} s, "
                  f"{sum(bool(x['failures']) for x in results)} failed", flush=True)
    t = totals(results, time.perf_counter() - t0)
    seeds = f"seeds {a.seed}..{a.seed + a.programs - 1}, budget {a.budget}" + (
        ", directed programs" if a.directed else "")
    print_figures(t, seeds)
    if a.json:
        a.json.parent.mkdir(parents=True, exist_ok=True)
        a.json.write_text(json.dumps(dict(seeds=seeds, totals=t, programs=results), indent=1))
    return 1 if t["failed"] else 0


if __name__ == "__main__":
    sys.exit(main())
