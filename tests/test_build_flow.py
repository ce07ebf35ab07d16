# SPDX-License-Identifier: BSD-2-Clause
"""The Verilog flow of ``rtl/flow/build.py`` keeps Amaranth's semantics.

A combinational block with every kind of operand the ``widen_map.v`` rules
rewrite (mixed widths and signedness, truncating and extending results,
zero-width operands, shifts wider and narrower than their result, logical
not of a vector, If/Elif priority and overlapping Switch cases that
``pmuxtree`` turns into ``?:``) goes through ``rtl.flow.build.convert`` and Icarus;
every output must equal Amaranth's own simulation on random inputs.
"""

import shutil
import subprocess

import numpy as np
import pytest
from amaranth import C, Cat, Module, Mux, Signal, signed, unsigned
from amaranth.lib import wiring
from amaranth.lib.wiring import In, Out
from amaranth.sim import Simulator

from rtl.flow.build import convert, lint

OUTPUTS = {
    "add": signed(9), "sub_trunc": signed(6), "add_wide": signed(16), "sub_u": unsigned(14),
    "lt": 1, "ge": 1, "eq": 1, "ne": 1, "le_mixed": 1, "gt": 1,
    "lnot": 1, "lnot_any": 1, "land": 1,
    "shl": signed(15), "shr": signed(7), "shr_u": unsigned(4), "sshr_wide": signed(20),
    "shl_narrow": unsigned(3), "shift_var": unsigned(9), "shift_sig": signed(10),
    "cat_zero": unsigned(8), "neg": signed(10), "mux": signed(12),
    "prio": unsigned(3), "cases": unsigned(4),
}


class Mixed(wiring.Component):
    def __init__(self):
        sig = {"a": In(signed(7)), "b": In(5), "c": In(signed(12)), "sh": In(3)}
        sig.update({k: Out(v) for k, v in OUTPUTS.items()})
        super().__init__(sig)

    def elaborate(self, platform):
        m = Module()
        a, b, c, sh = self.a, self.b, self.c, self.sh
        m.d.comb += [
            self.add.eq(a + b),
            self.sub_trunc.eq(a - c),
            self.add_wide.eq(a + c + b),
            self.sub_u.eq(b - a),
            self.lt.eq(a < b),
            self.ge.eq(c >= a),
            self.eq.eq(b == a),
            self.ne.eq(c != 5),
            self.le_mixed.eq(a.as_unsigned() <= c),
            self.gt.eq(c[:4] > b),
            self.lnot.eq(~b.bool()),
            self.lnot_any.eq(~(a & c[:7]).any()),
            self.land.eq(b.bool() & c.bool()),
            self.shl.eq(a << sh),
            self.shr.eq(c >> sh),
            self.shr_u.eq(b >> sh),
            self.sshr_wide.eq(c.as_signed() >> sh),
            self.shl_narrow.eq(b << sh),
            self.shift_var.eq(Cat(b, a).bit_select(sh, 9)),
            self.shift_sig.eq(c.shift_right(3) + a.shift_left(2)),
            self.cat_zero.eq(Cat(C(0, 0), b) + Cat(b, C(0, 0))),
            self.neg.eq(-a),
            self.mux.eq(Mux(b[0], a, c)),
        ]
        with m.If(b[4]):
            m.d.comb += self.prio.eq(1)
        with m.Elif(a < 0):
            m.d.comb += self.prio.eq(2)
        with m.Elif(sh == 3):
            m.d.comb += self.prio.eq(3)
        with m.Switch(b):
            with m.Case("1---0"):
                m.d.comb += self.cases.eq(1)
            with m.Case("1----"):            # overlaps the one above: the first wins
                m.d.comb += self.cases.eq(2)
            with m.Case(3, 5, 7):
                m.d.comb += self.cases.eq(3)
            with m.Default():
                m.d.comb += self.cases.eq(4)
        return m


def _amaranth_outputs(vectors):
    dut = Mixed()
    out = []

    async def tb(ctx):
        for a, b, c, sh in vectors:
            ctx.set(dut.a, a)
            ctx.set(dut.b, b)
            ctx.set(dut.c, c)
            ctx.set(dut.sh, sh)
            out.append([ctx.get(getattr(dut, k).as_unsigned()) for k in OUTPUTS])

    sim = Simulator(dut)
    sim.add_testbench(tb)
    sim.run()
    return out


def test_flow_matches_amaranth(tmp_path):
    if shutil.which("iverilog") is None:
        pytest.fail("iverilog is not installed (.ci/run installs it)")
    seed = 20261213
    rng = np.random.default_rng(seed)
    n = 400
    vectors = list(zip(rng.integers(-64, 64, n).tolist(), rng.integers(0, 32, n).tolist(),
                       rng.integers(-2048, 2048, n).tolist(), rng.integers(0, 8, n).tolist()))
    expected = _amaranth_outputs(vectors)

    (tmp_path / "mixed.v").write_text(convert(Mixed(), "mixed"))
    with open(tmp_path / "vec.hex", "w") as f:
        for a, b, c, sh in vectors:
            f.write(f"{(a & 0x7f) | (b << 7) | ((c & 0xfff) << 12) | (sh << 24):07x}\n")
    outs = " ".join(f'$write(" %0d", {k});' for k in OUTPUTS)
    (tmp_path / "tb.v").write_text(f"""
module tb;
  reg [26:0] vec [0:{n - 1}];
  reg signed [6:0] a; reg [4:0] b; reg signed [11:0] c; reg [2:0] sh;
{"".join(f"  wire [{(OUTPUTS[k] if isinstance(OUTPUTS[k], int) else OUTPUTS[k].width) - 1}:0] {k};" + chr(10) for k in OUTPUTS)}
  mixed dut(.a(a), .b(b), .c(c), .sh(sh), {", ".join(f".{k}({k})" for k in OUTPUTS)});
  integer i;
  initial begin
    $readmemh("vec.hex", vec);
    for (i = 0; i < {n}; i = i + 1) begin
      {{sh, c, b, a}} = vec[i][26:0];
      #1; {outs} $write("\\n");
    end
    $finish;
  end
endmodule
""")
    subprocess.run(["iverilog", "-g2012", "-o", "sim.vvp", "tb.v", "mixed.v"], cwd=tmp_path,
                   check=True)
    r = subprocess.run(["vvp", "-n", "sim.vvp"], cwd=tmp_path, check=True, capture_output=True,
                       text=True)
    got = [list(map(int, line.split())) for line in r.stdout.splitlines()
           if line.strip() and not line.startswith(("VCD", "WARNING"))]
    assert len(got) == n, r.stdout[-2000:]
    for i, (g, e) in enumerate(zip(got, expected)):
        bad = {k: (gv, ev) for k, gv, ev in zip(OUTPUTS, g, e) if gv != ev}
        assert not bad, f"seed {seed}, vector {i} {vectors[i]}: (verilog, amaranth) {bad}"


def test_flow_lints_clean(tmp_path):
    """The same block under ``verilator --lint-only -Wall``: none of the width,
    case or file-name warnings that Amaranth's own Verilog backend gives it."""
    path = tmp_path / "mixed.v"
    path.write_text(convert(Mixed(), "mixed"))
    ok, counts, text = lint(path, top="mixed")
    assert ok, text
    assert set(counts) <= {"UNUSEDSIGNAL"}, counts


MODULE = """module m(input wire c, input wire d, output reg q, output reg r, output reg s);
  always @(posedge c)
    q <= d;
  always @(posedge c) begin
    s = d;
  end
  always @(posedge c)
    if (d) r <= q;
endmodule
"""


def test_register_processes_merged_per_clock():
    from rtl.flow.build import merge_register_processes
    out = merge_register_processes(MODULE)
    # the two one-statement non-blocking processes become one, before endmodule
    assert out.count("always @(posedge c)") == 2
    tail = out[out.index("  end\n") + 6:]
    assert "always @(posedge c) begin\n    q <= d;\n    if (d) r <= q;\n  end\nendmodule" in tail
    # the begin/end process (a blocking assignment) is left where it was
    assert "always @(posedge c) begin\n    s = d;\n  end" in out
    with pytest.raises(ValueError, match="exactly one module"):
        merge_register_processes(MODULE + MODULE)


def test_merged_top_keeps_every_register():
    """The emitted top keeps each of Yosys's non-blocking assignments, in a
    handful of processes instead of hundreds."""
    from rtl.flow.build import merge_register_processes
    from rtl.top import MosseTracker
    text = convert(MosseTracker(), "mosse_tracker")
    assert text.count(" <= ") > 400
    assert text.count("always @(posedge") < 50
    assert merge_register_processes(text) == text   # nothing left to gather
