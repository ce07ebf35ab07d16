# SPDX-License-Identifier: BSD-2-Clause
"""The tracker core's step table, measured: one frame of
:class:`rtl.core.TrackerCore` in the Amaranth simulator, with the clocks
its sequencer spends in each step.

A step is a run of clocks with the same sequencer state and stream routing
(``TrackerCore.probe``: the FSM state, the FFT's input and output
selection). No step's duration depends on the image or on A, B and Hc
(every unit runs a fixed number of clocks per sample), so the frame is
random grey cells and the filter all zeros. The steps the core counts in
``CYCLES`` add up to it, which the run checks.

``python -m sim.steps`` prints the table; ``--docs FILE`` writes it into
``FILE`` between the markers :data:`BEGIN` and :data:`END`.
"""

import argparse
import json

import numpy as np

__all__ = ["measure_steps", "step_rows", "markdown", "BEGIN", "END"]

BEGIN, END = "<!-- python -m sim.steps: begin -->", "<!-- python -m sim.steps: end -->"
#: What each step does, by (state, FFT input, FFT output) routing.
_NAMES = {
    ("T_READ2", None, None): "window pass 1 and its statistics (reader, preprocessor)",
    ("T_WAIT", 0, "cmul"): "window pass 2 into the forward FFT's rows",
    ("T_WAIT", 1, "cmul"): "forward columns, then the spectrum through F*Hc into the inverse rows",
    ("T_WAIT", None, "peak"): "inverse columns, the response into the peak search, PSR",
    ("T_POS", None, None): "the centre pass's displacement at its scale (two shift-and-add "
                           "products)",
    ("PUBLISH", None, None): "POSITION and the position interrupt",
    ("T_SCALE", None, None): "the winner's scale for the update",
    ("U_READ2", None, None): "update window pass 1 and its statistics",
    ("U_WAIT", None, None): "update window through the FFT, A/B update and Hc (dividers)",
    ("FINISH", None, None): "CYCLES and the frame_done interrupt",
}
_OUT = {0: "cmul", 1: "peak", 2: "update"}


def _big_items(grey, cx, cy, p):
    """The front end's big-window stream (step 1) around ``(cx, cy)``, in raster order."""
    items = []
    for r in range(p.big_h):
        for c in range(p.big_w):
            items.append({"grey": int(grey[cy - p.win_h + r, cx - p.win_w + c]), "col": c,
                          "row": r, "in_win": 0, "first": 0, "last": 0})
    items[0]["first"] = items[-1]["last"] = 1
    return items


def measure_steps(params=None, scale_step=20, seed=0):
    """Run one tracked frame; returns ``(runs, cycles)``: the sequencer's
    runs ``(state, in_sel, out_sel, waiting, clocks)`` from its first clock
    out of IDLE to FINISH, and the CYCLES register after it."""
    from amaranth import Module
    from amaranth.sim import Simulator
    from rtl.core import TrackerCore
    from rtl.spec.params import FixedParams
    from rtl.spec.regmap import COAST_RATE_RESET, SCALE_LIMIT_RESET
    p = params or FixedParams()
    dut = TrackerCore(p)
    rng = np.random.default_rng(seed)
    fw, fh = 4 * p.big_w, 4 * p.big_h
    grey = rng.integers(0, 1 << p.grey_bits, size=(fh, fw))
    cx, cy = fw // 2, fh // 2
    log = {"trace": []}

    def sample(ctx, names):
        pr = dut.probe
        t = (names[ctx.get(pr["state"])], ctx.get(pr["in_sel"]), ctx.get(pr["out_sel"]),
             ctx.get(pr["waiting"]))
        log["trace"].append(t)
        return t[0]

    async def bench(ctx):
        for sig, v in ((dut.frame_w, fw), (dut.frame_h, fh), (dut.in_sync, 1), (dut.init_x, cx),
                       (dut.init_y, cy), (dut.scale_step, scale_step), (dut.box_w, 40),
                       (dut.box_h, 40), (dut.operate, 1), (dut.track, 1), (dut.update, 1),
                       # the register file's resets; no PSR gate nor coast: the update always runs
                       (dut.scale_limit, SCALE_LIMIT_RESET), (dut.coast_rate, COAST_RATE_RESET)):
            ctx.set(sig, v)
        ctx.set(dut.cmd_start_at_init, 1)
        await ctx.tick()
        ctx.set(dut.cmd_start_at_init, 0)
        while ctx.get(dut.busy):
            await ctx.tick()
        names = {v: k for k, v in dut.probe["encoding"].items()}
        for it in _big_items(grey, cx, cy, p) + [None]:
            ctx.set(dut.big.valid, it is not None)
            if it is not None:
                ctx.set(dut.big.payload, it)
            ctx.set(dut.big_done, it is None)
            sample(ctx, names)
            await ctx.tick()
        ctx.set(dut.big.valid, 0)
        ctx.set(dut.big_done, 0)
        while sample(ctx, names) != "FINISH":
            await ctx.tick()
        await ctx.tick()
        log["cycles"] = ctx.get(dut.cycles)

    m = Module()
    m.submodules.dut = dut
    sim = Simulator(m)
    sim.add_clock(1e-8)
    sim.add_testbench(bench)
    sim.run()
    return _runs(log["trace"]), log["cycles"]


def _runs(trace):
    """Runs of equal ``(state, in_sel, out_sel, waiting)`` from the first
    clock out of IDLE to FINISH."""
    start = next(i for i, t in enumerate(trace) if t[0] != "IDLE")
    runs = []
    for t in trace[start:]:
        if runs and tuple(runs[-1][:4]) == t:
            runs[-1][4] += 1
        else:
            runs.append([*t, 1])
    return [tuple(r) for r in runs]


def _key(state, in_sel, out_sel):
    if state != "T_WAIT":
        return (state, None, None)
    if _OUT[out_sel] == "cmul":
        return (state, in_sel, "cmul")
    return (state, None, _OUT[out_sel])


def step_rows(runs):
    """``[(pass, step, clocks, counted)]``: the runs merged by step, the
    tracking steps numbered by pass (``pass`` 0 for the frame's other
    steps); ``counted`` is False for the clocks CYCLES leaves out (the wait
    for the rest of the big window)."""
    rows, npass, prev = [], 0, None
    for state, in_sel, out_sel, waiting, n in runs:
        if state == "T_READ2" and prev != "T_READ2":
            npass += 1
        prev = state
        k = _key(state, in_sel, out_sel)
        name = _NAMES.get(k, f"{state}")
        if state == "U_BIG":
            name = ("waiting for the rest of the big window" if waiting
                    else "the update's start, the big window whole")
        pas = npass if state in ("T_READ2", "T_WAIT") else 0
        if rows and rows[-1][:2] == (pas, name) and rows[-1][3] == (not waiting):
            rows[-1] = (pas, name, rows[-1][2] + n, not waiting)
        else:
            rows.append((pas, name, n, not waiting))
    return rows


def markdown(rows, cycles, params, scale_step):
    """The table, with its total checked against CYCLES."""
    counted = sum(n for _, name, n, c in rows if c and name != _NAMES[("FINISH", None, None)])
    out = [f"| pass | step ({params.win_w}x{params.win_h}, `SCALE.step` {scale_step}) | clocks |",
           "|---|---|---|"]
    for pas, name, n, c in rows:
        out.append(f"| {pas or ''} | {name}{'' if c else ' (not in CYCLES)'} | {n:,} |")
    out.append(f"| | **total counted (equals CYCLES: {cycles:,})** | **{counted:,}** |")
    if counted != cycles:
        raise RuntimeError(f"the steps add up to {counted} clocks, CYCLES reads {cycles}")
    return "\n".join(out)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scale-step", type=int, default=None,
                    help="SCALE.step (default: the one make eval runs)")
    ap.add_argument("--docs", help="Markdown file whose step table is rewritten")
    ap.add_argument("--json", help="write the rows here")
    a = ap.parse_args(argv)
    from rtl.spec.params import FixedParams
    from sim.eval.protocol import TRACKER_SETTINGS
    step = TRACKER_SETTINGS["scale_step"] if a.scale_step is None else a.scale_step
    p = FixedParams()
    runs, cycles = measure_steps(p, step)
    rows = step_rows(runs)
    table = markdown(rows, cycles, p, step)
    print(table)
    if a.json:
        with open(a.json, "w") as f:
            json.dump(dict(rows=rows, cycles=cycles, scale_step=step), f, indent=1)
    if a.docs:
        from rtl.flow.tools import replace_block
        replace_block(a.docs, "\n".join([BEGIN, "", table, "", END]), BEGIN, END)
        print(f"wrote the step table into {a.docs}")
    return rows


if __name__ == "__main__":
    main()
