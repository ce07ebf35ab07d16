# SPDX-License-Identifier: BSD-2-Clause
"""Which memory of the PL goes to UltraRAM: the one place the mapping is
chosen (``docs/bram_layout.md``, "Block RAM and UltraRAM").

The ZCU104's XCZU7EV has 96 URAM288 blocks (4K x 72 bits each) beside its
block RAM. Yosys's ``synth_xilinx -family xcup`` maps a memory there when it
carries ``ram_style = "ultra"`` and its ports fit a URAM288: one clock for
both ports, each port read or written (a write does not change that port's
read data). Memories marked here get the attribute; every other memory is
block RAM (or logic) as Yosys chooses:

* ``fft_work`` (the 2-D FFT's working memory, ``W*H`` words of 64 bits,
  one write and one read port on the core clock): one URAM288 instead of
  eight RAMB36 at 64x64;
* ``big_window`` (the four parity banks of the captured big window, one
  write and one read port each, on the core clock): one URAM288 a bank;
* ``coef`` and ``patch`` stay block RAM: their PS ports run on the BRAM
  controllers' own clocks (``bram_coef_clk``, ``bram_patch_clk``), and a
  URAM288 has one clock for both ports (Yosys finds no mapping for them).
"""

__all__ = ["MEMORIES", "URAM_MEMORIES", "ram_attrs"]

#: Every memory the mapping knows, by name.
MEMORIES = ("fft_work", "big_window", "coef", "patch")
#: The memories marked for UltraRAM.
URAM_MEMORIES = frozenset({"fft_work", "big_window"})


def ram_attrs(name):
    """Synthesis attributes of memory ``name`` (one of :data:`MEMORIES`):
    ``{"ram_style": "ultra"}`` for :data:`URAM_MEMORIES`, else none.

    Raises
    ------
    ValueError
        An unknown name.
    """
    if name not in MEMORIES:
        raise ValueError(f"memory {name!r} is not one of {MEMORIES}")
    return {"ram_style": "ultra"} if name in URAM_MEMORIES else {}
