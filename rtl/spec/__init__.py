"""The specification layer: parameters, fixed-point primitives, register map, BRAM layouts, video timing."""
