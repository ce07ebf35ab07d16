# SPDX-License-Identifier: BSD-2-Clause
"""``python -m sim.run`` answers bad input with one clear line and exit status 2."""

import pytest

from sim import run

BAD = [
    (["--sequence", "nosuch"], "unknown sequence 'nosuch'"),
    (["--width", "0"], "must be positive"),
    (["--width", "-8"], "must be positive"),
    (["--width", "642"], "not a multiple of 4"),
    (["--width", "64", "--height", "64"], "too big for the 64x64 frame"),
    (["--frames", "1"], "need at least 2"),
    (["--out", "/dev/null/x"], "--out /dev/null/x: cannot write there"),
    (["--backend", "verilator", "--width", "4200"], "larger than the 4096x2160 the RTL is "
                                                     "elaborated for"),
    (["--backend", "cocotb", "--width", "4200"], "larger than the 4096x2160"),
]


@pytest.mark.parametrize("args,expected", BAD, ids=[" ".join(a) for a, _ in BAD])
def test_bad_input_is_one_line(capsys, args, expected):
    with pytest.raises(SystemExit) as e:
        run.main(["--no-progress", "--frames", "2", *args] if "--frames" not in args
                 else ["--no-progress", *args])
    assert e.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    assert err[0].startswith("python -m sim.run: error: ") and expected in err[0], err[0]


def test_rtl_tracker_refuses_a_frame_larger_than_the_build():
    import numpy as np
    from sim.cosim.rtl_run import RtlTracker
    with RtlTracker() as t, pytest.raises(ValueError, match=r"frame 4200x2160 is larger than "
                                                            r"the 4096x2160"):
        t.init(np.zeros((2160, 4200, 3), np.uint8), (100, 100, 40, 40))
    assert t.proc is None       # nothing was started
