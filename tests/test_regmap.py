# SPDX-License-Identifier: BSD-2-Clause
"""The register map's generated outputs and hand-written copies agree with
``rtl/spec/regmap.py``: ``docs/registers.md`` is fresh, the C header compiles and
carries every value, and the PS driver's constants match both ways."""

import pathlib
import re
import shutil
import subprocess

import pytest

import sw_ps.regs as swregs
from rtl.spec import regdoc
from rtl.axil_regs import AxiLiteRegs, RegFileModel, config_constants
from rtl.spec.regmap import ADDR_WIDTH, ID_VALUE, REGISTERS, by_name
from sw_ps.regs import Regs

ROOT = pathlib.Path(__file__).resolve().parent.parent
DOC = ROOT / "docs" / "registers.md"


# -- the map itself ---------------------------------------------------------------


def test_map_sanity():
    assert ID_VALUE.to_bytes(4, "big") == b"MOS4"
    assert by_name("ID").reset == ID_VALUE
    names = [r.name for r in REGISTERS]
    assert len(set(names)) == len(names)
    for r in REGISTERS:
        assert r.offset < 1 << ADDR_WIDTH
        assert len({f.name for f in r.fields}) == len(r.fields), r.name
    # CONFIG must hold what FixedParams allows (win up to 1024, widths up to 64)
    cfg = by_name("CONFIG")
    assert 1 << cfg.field("log2_win_w").width > 10
    assert 1 << cfg.field("fft_width").width > 32
    assert 1 << cfg.field("coef_width").width > 64
    AxiLiteRegs(constants=config_constants())     # the default parameters fit


def test_map_follows_params():
    from rtl.spec.params import FixedParams
    from rtl.spec.regmap import registers
    p = FixedParams(grey_weights=(1, 2, 3), psr_frac=12)
    regs = registers(p)
    assert by_name("GREY_WEIGHTS", regs).reset == 1 | 2 << 8 | 3 << 16
    assert by_name("GREY_WEIGHTS").reset == 77 | 150 << 8 | 29 << 16
    assert "Q20.12" in by_name("PSR", regs).fields[0].doc
    assert "Q16.16" in by_name("PSR").fields[0].doc
    # only resets and texts change: offsets, kinds and field positions stay
    shape = lambda rs: [(r.name, r.offset, r.access, [(f.name, f.lsb, f.width) for f in r.fields])
                        for r in rs]
    assert shape(regs) == shape(REGISTERS)
    assert registers() == REGISTERS
    with pytest.raises(TypeError, match="FixedParams"):
        registers({"grey_weights": (1, 2, 3)})


def test_framing_errors_named_once():
    from rtl.spec.regmap import ERROR_COUNTER_WIDTH, FRAMING_ERRORS
    from rtl.stream.frontend import ERROR_PORTS, VideoFrontEnd
    from rtl.stream.frontend_model import ERROR_NAMES
    assert ERROR_NAMES == tuple(FRAMING_ERRORS)
    assert ERROR_PORTS == tuple(f"err_{n}" for n in FRAMING_ERRORS)
    fe = VideoFrontEnd()
    for n, (reg, fld) in FRAMING_ERRORS.items():
        assert len(getattr(fe, f"err_{n}")) == ERROR_COUNTER_WIDTH
        assert by_name(reg).field(fld).width == ERROR_COUNTER_WIDTH


# -- docs/registers.md --------------------------------------------------------------


def test_registers_md_is_fresh():
    """Regenerate with ``python -m rtl.spec.regdoc --docs docs/registers.md``."""
    assert DOC.read_text() == regdoc.markdown(), \
        "docs/registers.md is stale: run python -m rtl.spec.regdoc --docs docs/registers.md"


def test_registers_md_content():
    text = regdoc.markdown()
    for r in REGISTERS:
        assert f"## {r.name}\n" in text
        assert f"`0x{r.offset:03X}`" in text
        for f in r.fields:
            assert f"`{f.name}`" in text
    for rule in ("`rw`", "`ro`", "`w1c`", "`wo`", "SLVERR", "`WSTRB`"):
        assert rule in text, rule


# -- C header ----------------------------------------------------------------------


def header_defines(text):
    return {m.group(1): int(m.group(2), 0) for m in
            re.finditer(r"^#define (\w+) (0x[0-9A-F]+|\d+)u?$", text, re.M)}


def expected_defines():
    d = {"MOSSE4K_ADDR_WIDTH": ADDR_WIDTH, "MOSSE4K_ID_VALUE": ID_VALUE}
    for r in REGISTERS:
        n = f"MOSSE4K_{r.name}"
        d[n + "_OFFSET"] = r.offset
        d[n + "_RESET"] = r.reset
        for f in r.fields:
            fn = f"{n}_{f.name.upper()}"
            d.update({fn + "_SHIFT": f.lsb, fn + "_WIDTH": f.width, fn + "_MASK": f.mask,
                      fn + "_RESET": f.reset})
    return d


def test_header_values():
    text = regdoc.c_header()
    assert header_defines(text) == expected_defines()
    assert "#ifndef MOSSE4K_REGS_H" in text
    assert text.rstrip().endswith("#endif /* MOSSE4K_REGS_H */")
    assert "Generated" in text.splitlines()[3]


def test_cli_writes_both(tmp_path):
    docs, header = tmp_path / "d" / "registers.md", tmp_path / "h" / "mosse4k_regs.h"
    assert regdoc.main(["--docs", str(docs), "--header", str(header)]) == 0
    assert docs.read_text() == regdoc.markdown()
    assert header.read_text() == regdoc.c_header()
    with pytest.raises(SystemExit):
        regdoc.main([])


def test_header_compiles(tmp_path):
    # the PS software's compiler is what this checks; the build machine has one
    assert shutil.which("cc"), "no C compiler (cc) to check the generated header with"
    (tmp_path / "mosse4k_regs.h").write_text(regdoc.c_header())
    checks = [f"_Static_assert({k} == {v}u, \"{k}\");" for k, v in expected_defines().items()]
    src = tmp_path / "check.c"
    src.write_text('#include "mosse4k_regs.h"\n#include "mosse4k_regs.h"\n' + "\n".join(checks)
                   + "\nint main(void) { return 0; }\n")
    r = subprocess.run(["cc", "-std=c11", "-Wall", "-Wextra", "-Werror", "-fsyntax-only",
                        "-I", str(tmp_path), str(src)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr


# -- sw_ps/regs.py --------------------------------------------------------------------


def driver_constants():
    return {k: v for k, v in vars(swregs).items() if re.fullmatch(r"[A-Z][A-Z0-9_]*", k)
            and isinstance(v, int)}


def map_constants():
    want = {"ID_VALUE": ID_VALUE}
    for r in REGISTERS:
        want[r.name] = r.offset
        for f in r.fields:
            n = f"{r.name}_{f.name.upper()}"
            want[n + "_SHIFT"] = f.lsb
            want[n + "_MASK"] = f.mask
            if f.width == 1:
                want[n] = f.mask
    return want


def test_driver_constants_match_map_both_ways():
    have, want = driver_constants(), map_constants()
    missing = sorted(set(want) - set(have))
    extra = sorted(set(have) - set(want))
    assert not missing, f"sw_ps/regs.py lacks {missing}"
    assert not extra, f"sw_ps/regs.py has constants not in the map: {extra}"
    wrong = {k: (hex(have[k]), hex(want[k])) for k in want if have[k] != want[k]}
    assert not wrong, f"sw_ps/regs.py (have, map): {wrong}"


def test_driver_tables_match_map():
    assert swregs.ACCESS == {r.name: r.access for r in REGISTERS}
    assert swregs.FIELDS == {r.name: tuple(f.name for f in sorted(r.fields, key=lambda f: f.lsb))
                             for r in REGISTERS}
    assert list(swregs.ACCESS) == [r.name for r in REGISTERS]


class ModelBus:
    """The register file model behind the driver's bus interface."""

    def __init__(self):
        self.model = RegFileModel(AxiLiteRegs(constants=config_constants()))
        self.log = []

    def read32(self, addr):
        resp, data = self.model.read(addr)
        assert resp == 0, f"SLVERR reading {addr:#x}"
        self.log.append(("r", addr))
        return data

    def write32(self, addr, value, strb=0xF):
        resp, pulses = self.model.write(addr, value, strb)
        assert resp == 0, f"SLVERR writing {addr:#x}"
        self.log.append(("w", addr, value, strb))
        return pulses


def test_regs_helper():
    bus = ModelBus()
    regs = Regs(bus)
    assert regs.read("ID") == ID_VALUE
    assert regs.fields("CONFIG") == config_constants()["CONFIG"]
    assert regs.field("BOX_SIZE", "thickness") == 1
    regs.write("CONTROL", operate=1, box_en=1)
    regs.write("CONTROL", track=1)              # read-modify-write keeps the others
    assert regs.fields("CONTROL") == dict(operate=1, track=1, update=0, box_en=1)
    regs.write("INIT_POS", x=3839, y=2159)
    assert (regs.field("INIT_POS", "x"), regs.field("INIT_POS", "y")) == (3839, 2159)
    bus.model.set_bits("FLAGS", 0xFF)
    bus.log.clear()
    regs.write("FLAGS", framing=1)              # w1c: no read, only that bit
    assert bus.log == [("w", swregs.FLAGS, swregs.FLAGS_FRAMING, 0xF)]
    assert regs.read("FLAGS") == 0xFF & ~swregs.FLAGS_FRAMING
    bus.log.clear()
    regs.write("COMMAND", capture_patch=1, start_at_init=1)
    assert bus.log == [("w", swregs.COMMAND, 0b1001, 0xF)]
    bus.model.inputs["POSITION", "x"] = 100
    assert regs.field("POSITION", "x") == 100
    regs.write_raw("GREY_WEIGHTS", 0x00030201, strb=0b0011)
    assert regs.fields("GREY_WEIGHTS") == dict(r=1, g=2, b=29)


@pytest.mark.parametrize("call,exc", [
    (lambda r: r.read("NOPE"), KeyError),
    (lambda r: r.field("CONTROL", "nope"), KeyError),
    (lambda r: r.write("NOPE", x=1), KeyError),
    (lambda r: r.write("CONTROL", nope=1), KeyError),
    (lambda r: r.write("STATUS", busy=1), ValueError),
    (lambda r: r.write("CONTROL"), ValueError),
    (lambda r: r.write("CONTROL", operate=2), ValueError),
    (lambda r: r.write("INIT_POS", x=-1), ValueError),
    (lambda r: r.write_raw("CONTROL", 1 << 32), ValueError),
])
def test_regs_helper_errors(call, exc):
    with pytest.raises(exc):
        call(Regs(ModelBus()))
    with pytest.raises(TypeError, match="read32"):
        Regs(object())
