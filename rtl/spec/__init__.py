# SPDX-License-Identifier: BSD-2-Clause
"""The specification layer: parameters, fixed-point primitives, register map, BRAM layouts, video timing."""
