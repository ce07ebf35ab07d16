# SPDX-License-Identifier: BSD-2-Clause
# mosse4k: every target bootstraps its own virtual environment on first use.
PYTHON_SYS ?= python3
VENV       := .venv
PY         := $(VENV)/bin/python
STAMP      := $(VENV)/.installed

FRAMES ?=
SEQ    ?=
SIM    ?= verilator
JOBS   ?= auto

.PHONY: all venv sim test test-fast formal lint-imports bench synth verilog lint eval scenes docs fuzz clean distclean help

help:
	@echo "make all          - verilog, lint, docs and test"
	@echo "make sim          - run the default synthetic 4K sequence (FRAMES=, SEQ=, SIM=verilator|cocotb|icarus|model)"
	@echo "make test         - all tests (pytest, cocotb, lint, import layers)"
	@echo "make test-fast    - the tests without the long 4K simulations (pytest -m \"not long\")"
	@echo "make formal       - the formal proofs (SymbiYosys), prints each one's runtime"
	@echo "make fuzz         - control-plane fuzzing of the emitted design (PROGRAMS=, SEED=), writes build/fuzz/fuzz.json"
	@echo "make lint-imports - the import-layer contracts of pyproject.toml"
	@echo "make bench        - benchmarks, writes build/bench/bench.json"
	@echo "make synth        - Yosys synth_xilinx resource counts, writes build/synth/resources.json"
	@echo "make verilog      - emit build/verilog/*.v and the register header"
	@echo "make lint         - verilator --lint-only -Wall on the emitted Verilog"
	@echo "make eval         - tracker evaluation, writes build/eval/ and docs/evaluation.md"
	@echo "make scenes       - write the synthetic suite to build/scenes in OTB layout"
	@echo "make docs         - regenerate the generated documentation (docs/registers.md)"
	@echo "make clean        - remove build/; make distclean also removes $(VENV)"

venv: $(STAMP)

$(STAMP): pyproject.toml
	@test -x $(PY) || $(PYTHON_SYS) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -e .
	@touch $@

sim: $(STAMP)
	$(PY) -m sim.run $(if $(FRAMES),--frames $(FRAMES)) $(if $(SEQ),--sequence $(SEQ)) --backend $(SIM) --out build/sim

all: verilog lint docs test

test: $(STAMP)
	$(PY) -m pytest -n $(JOBS) --maxschedchunk 1 -q

test-fast: $(STAMP)
	$(PY) -m pytest -n $(JOBS) -q -m "not long"

formal: $(STAMP)
	$(PY) -m rtl.formal --out build/formal

PROGRAMS ?= 1000
SEED     ?= 1

fuzz: $(STAMP)
	$(PY) -m sim.fuzz --seed $(SEED) --programs $(PROGRAMS) --directed --json build/fuzz/fuzz.json

lint-imports: $(STAMP)
	$(VENV)/bin/lint-imports

docs: $(STAMP)
	$(PY) -m rtl.spec.regdoc --docs docs/registers.md

bench: $(STAMP)
	@mkdir -p build/bench
	$(PY) -m sim.fft_sqnr --json build/bench/fft_sqnr.json
	$(PY) -m sim.bench --out build/bench --docs docs/simulation.md --core-docs docs/core.md
	$(PY) -m sim.steps --docs docs/core.md --json build/bench/steps.json

synth: $(STAMP)
	$(PY) -m rtl.flow.synth --out build/synth --docs docs/core.md

verilog: $(STAMP)
	$(PY) -m rtl.flow.build --out build/verilog

lint: $(STAMP)
	$(PY) -m rtl.flow.build --out build/verilog --lint

scenes: $(STAMP)
	$(PY) -m sim.scenes --out build/scenes

eval: $(STAMP)
	$(PY) -m sim.eval --out build/eval --sequences ../shared/data/otb --underwaterize --docs docs/evaluation.md

clean:
	rm -rf build sim_build

distclean: clean
	rm -rf $(VENV)
