# SPDX-License-Identifier: BSD-2-Clause
"""Every make target that ``make help`` advertises or ``.PHONY`` declares has a rule."""

import pathlib
import re
import subprocess



ROOT = pathlib.Path(__file__).resolve().parents[1]


def _make(*args):
    return subprocess.run(["make", "--no-print-directory", "-C", str(ROOT), *args],
                          capture_output=True, text=True)


def _advertised():
    text = (ROOT / "Makefile").read_text()
    phony = set(re.search(r"^\.PHONY:(.*)$", text, re.M).group(1).split())
    helped = set(re.findall(r"^make (\S+)", _make("help").stdout, re.M))
    return phony, helped


def test_advertised_targets_exist():
    phony, helped = _advertised()
    assert helped, "make help printed no targets"
    assert helped <= phony | {"distclean"}, f"advertised but not .PHONY: {helped - phony}"
    for target in sorted(phony | helped):
        # -n prints the recipe without running it; a target without a rule fails here
        r = _make("-n", target)
        assert r.returncode == 0, f"make {target}: {r.stderr.strip()}"


def test_unknown_target_fails():
    assert _make("-n", "no-such-target").returncode != 0
