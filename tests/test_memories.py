# SPDX-License-Identifier: BSD-2-Clause
"""The UltraRAM mapping (rtl/spec/memories.py): chosen in one place, carried
into the emitted Verilog as ``ram_style = "ultra"`` on exactly the memories
marked for it."""

import pytest
from amaranth.back import verilog

from rtl.coef_store import CoefStore
from rtl.fft.fft2d import FFT2D
from rtl.spec.memories import MEMORIES, URAM_MEMORIES, ram_attrs
from rtl.spec.params import FixedParams


def test_attrs_by_name():
    assert URAM_MEMORIES <= set(MEMORIES)
    for name in MEMORIES:
        assert ram_attrs(name) == ({"ram_style": "ultra"} if name in URAM_MEMORIES else {})
    with pytest.raises(ValueError, match="is not one of"):
        ram_attrs("fifo")


@pytest.mark.parametrize("component, marked", [
    (lambda: FFT2D(8, 8, width=16, twiddle_width=12), "fft_work" in URAM_MEMORIES),
    (lambda: CoefStore(FixedParams(win_w=16, win_h=16, psr_exclude=5)), "coef" in URAM_MEMORIES),
])
def test_emitted_verilog_carries_the_choice(component, marked):
    text = verilog.convert(component(), name="dut")
    assert ('(* ram_style = "ultra" *)' in text) == marked
