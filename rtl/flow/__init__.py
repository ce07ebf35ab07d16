# SPDX-License-Identifier: BSD-2-Clause
"""The flow layer: Verilog emission, lint, synthesis and the simulator environment."""
