"""The flow layer: Verilog emission, lint, synthesis and the simulator environment."""
