# SPDX-License-Identifier: BSD-2-Clause
"""The import layers of docs/architecture.md, checked with import-linter.

The contracts live in ``pyproject.toml``. These tests run them on the tree,
check that every module is placed in a layer, and show that an upward
import breaks them, on a copy of the tree.
"""

import pathlib
import shutil
import subprocess
import sys

import pytest

try:
    import tomllib
except ImportError:  # Python 3.10
    import tomli as tomllib

ROOT = pathlib.Path(__file__).resolve().parents[1]
PACKAGES = ("rtl", "sw_ps", "sim", "cocotb_tests")
LINT = pathlib.Path(sys.executable).parent / "lint-imports"


def _contracts():
    cfg = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["importlinter"]
    return {c["id"]: c for c in cfg["contracts"]}


def _lint(root):
    return subprocess.run([str(LINT), "--config", str(root / "pyproject.toml")], cwd=root,
                          capture_output=True, text=True,
                          env={"PATH": str(LINT.parent), "PYTHONPATH": str(root)})


def _modules(package):
    """Dotted names of the modules (not the packages) under ``package``."""
    base = ROOT / package
    out = set()
    for p in base.rglob("*.py"):
        if p.name == "__init__.py" or "__pycache__" in p.parts:
            continue
        out.add(".".join(p.relative_to(ROOT).with_suffix("").parts))
    return out


def _layer_members(layer):
    return [m.strip() for m in layer.replace("|", ":").split(":")]


def _placed(module, members):
    return [m for m in members if module == m or module.startswith(m + ".")]


def test_contracts_kept():
    r = _lint(ROOT)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "0 broken" in r.stdout, r.stdout


@pytest.mark.parametrize("package", ["rtl", "sim"])
def test_every_module_in_one_layer(package):
    members = [m for layer in _contracts()[package]["layers"] for m in _layer_members(layer)]
    for m in members:
        assert (ROOT / pathlib.Path(*m.split("."))).with_suffix(".py").exists() or \
            (ROOT / pathlib.Path(*m.split("."))).is_dir(), f"layer member {m} does not exist"
    for mod in sorted(_modules(package)):
        where = _placed(mod, members)
        assert len(where) == 1, f"{mod} is in {len(where)} layers of contract {package!r}: {where}"


def test_models_listed_as_numpy_only():
    """Every ``*_model`` module and ``rtl.fft.model`` is bound by the no-Amaranth contract."""
    sources = set(_contracts()["numpy-only"]["source_modules"])
    models = {m for m in _modules("rtl") if m.endswith("_model") or m == "rtl.fft.model"}
    assert models <= sources, f"models missing from the numpy-only contract: {models - sources}"


UPWARD = [
    ("rtl/spec/params.py", "import sim.scenes", "Packages"),
    ("rtl/spec/regmap.py", "import rtl.core", "rtl: flow"),
    ("rtl/cmul_model.py", "import amaranth", "never import Amaranth"),
    ("sim/model.py", "import sim.cosim.rtl_run", "sim: applications"),
    ("sw_ps/driver.py", "import cocotb_tests.tbutil", "Packages"),
]


@pytest.mark.parametrize("path,line,contract", UPWARD, ids=[u[0] for u in UPWARD])
def test_upward_import_breaks(tmp_path, path, line, contract):
    for pkg in PACKAGES:
        shutil.copytree(ROOT / pkg, tmp_path / pkg,
                        ignore=shutil.ignore_patterns("__pycache__", "*.v", "*.vlt"))
    shutil.copy(ROOT / "pyproject.toml", tmp_path / "pyproject.toml")
    assert _lint(tmp_path).returncode == 0, "the copy must pass before the change"
    target = tmp_path / path
    target.write_text(target.read_text() + f"\n{line}  # an upward import\n")
    r = _lint(tmp_path)
    assert r.returncode != 0, f"{line!r} in {path} was not caught:\n{r.stdout}"
    broken = [ln for ln in r.stdout.splitlines() if ln.endswith("BROKEN")]
    assert any(contract in ln for ln in broken), r.stdout
