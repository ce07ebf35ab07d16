# SPDX-License-Identifier: BSD-2-Clause
"""Co-simulation of the emitted Verilog: the system bench, emulated AXI BRAM controllers, the RTL tracker."""
