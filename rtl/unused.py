# SPDX-License-Identifier: BSD-2-Clause
"""Inputs a component ignores on purpose, said so in the netlist."""

from amaranth.hdl import Cat, Signal

__all__ = ["mark_unused"]


def mark_unused(m, name, *values):
    """Tie ``values`` to a kept signal called ``unused_<name>``.

    A port or stream field that a component does not need (the byte-lane bits
    of an AXI address, the write side of a read-only BRAM port, a framing flag
    that only the producer uses) would otherwise show up in
    ``verilator -Wall`` as UNUSEDSIGNAL. Verilator skips signals whose name
    contains ``unused`` (its default ``--unused-regexp``), which is the
    idiom its manual gives for this; the ``keep`` attribute stops Yosys from
    removing the signal. It drives nothing, so it costs no logic.
    """
    v = Cat(*values)
    s = Signal(len(v), name=f"unused_{name}", attrs={"keep": 1})
    m.d.comb += s.eq(v)
    return s
