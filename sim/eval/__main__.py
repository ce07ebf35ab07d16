# SPDX-License-Identifier: BSD-2-Clause
"""``python -m sim.eval``: see :mod:`sim.eval.cli`."""

import sys

from .cli import run

sys.exit(run())
