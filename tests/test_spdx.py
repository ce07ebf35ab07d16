# SPDX-License-Identifier: BSD-2-Clause
"""Every source file carries the project's SPDX licence line (LICENSE: BSD-2-Clause)."""

import pathlib
import subprocess

ROOT = pathlib.Path(__file__).resolve().parents[1]
TAG = "SPDX-License-Identifier: BSD-2-Clause"
SOURCE_SUFFIXES = {".py", ".v", ".vlt", ".c", ".toml"}


def _sources():
    out = subprocess.run(["git", "ls-files", "-co", "--exclude-standard"], cwd=ROOT,
                         capture_output=True, text=True, check=True).stdout.split()
    return [f for f in out if (ROOT / f).is_file()
            and (pathlib.Path(f).suffix in SOURCE_SUFFIXES or f in ("Makefile", ".ci/run"))]


def test_sources_found():
    assert len(_sources()) > 50


def test_every_source_has_spdx_line():
    missing = [f for f in _sources()
               if TAG not in "\n".join((ROOT / f).read_text().splitlines()[:3])]
    assert not missing, f"no '{TAG}' in the first 3 lines of: {missing}"
