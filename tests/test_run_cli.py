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
