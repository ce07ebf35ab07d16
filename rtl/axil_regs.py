# SPDX-License-Identifier: BSD-2-Clause
"""AXI4-Lite slave for the control and status registers, elaborated from
:data:`rtl.spec.regmap.REGISTERS`.

Nothing here knows an individual register: every port, flop and read-back
word follows from the map, so adding a register to ``rtl/spec/regmap.py`` is the
whole change.

Bus
---
``s_axi``, an :class:`rtl.interfaces.AxiLiteSignature` (flipped): 32-bit
data, ``addr_width``-bit byte addresses, no ``awprot``/``arprot`` (optional
in AXI4-Lite); the top level gives it Vivado's flat names. The low two
address bits are ignored (AXI4-Lite addresses a word; ``WSTRB`` selects the
bytes).

Write channel: ``AWREADY`` and ``WREADY`` are flops (high while the
respective holding register is empty), so AW and W may come in either order
or together. The write takes effect on the clock after both are held and the
B channel is free (empty, or handing its response over in that clock); the
response then waits in ``BVALID``/``BRESP`` for ``BREADY`` as long as it
takes. One write is in flight at a time, plus at most one accepted AW and W
waiting behind it.

Read channel: ``ARREADY`` is high while no response is pending; the word is
sampled at the AR handshake into ``RDATA`` and held with ``RVALID`` until
``RREADY``. Reads have no side effects (``w1c`` bits are cleared only by
writes).

Addresses not in the map answer SLVERR (``0b10``) on both channels; a read
returns 0 and a write changes nothing.

Field ports
-----------
Named ``<register>_<field>`` in lower case:

``rw``   ``Out(width)``, the register (init = the field's reset).
``ro``   ``In(width)``, sampled on a read; except constants (below).
``w1c``  ``In(width)`` ``<register>_<field>_set`` sets bits (set wins over a
         clear in the same clock), ``Out(width)`` ``<register>_<field>`` is
         the sticky value, and ``Out(width)`` ``<register>_<field>_clr``
         pulses the bits written with 1 (as ``wo`` does), whether they were
         set or not: the core acts on a clear (e.g. FLAGS.framing also
         clears the ERR_* counters) even when the flag was already 0 or a
         new error sets it again in the same clock.
``wo``   ``Out(width)``, high for one clock on each written 1 bit: the clock
         in which ``BVALID`` rises.

Read-only constants have no port: every field of the registers in
:data:`CONSTANT_REGISTERS` (``ID``, ``CONFIG``), every ``ro`` field with a
non-zero reset, and every field given in ``constants``. A constant reads
as its ``constants`` entry, else as its reset; so ``CONFIG`` reads 0 unless
the instantiating top passes the elaboration parameters (see
:func:`config_constants`), which makes a forgotten ``constants`` fail the
PS driver's configuration check instead of passing it by accident.
"""

import re

from amaranth import Cat, Const, Module, Mux, Signal
from amaranth.lib import wiring
from amaranth.lib.wiring import In, Out

from .interfaces import AxiLiteSignature
from .spec.params import FixedParams, ilog2
from .spec.regmap import ADDR_WIDTH, REGISTERS, Register
from .unused import mark_unused

__all__ = ["AxiLiteRegs", "RegFileModel", "CONSTANT_REGISTERS", "config_constants",
           "RESP_OKAY", "RESP_SLVERR"]

#: Registers whose fields are always constants (never an input port).
CONSTANT_REGISTERS = ("ID", "CONFIG")

RESP_OKAY = 0b00
RESP_SLVERR = 0b10

_IDENT = re.compile(r"[A-Za-z][A-Za-z0-9_]*\Z")


def config_constants(params=None):
    """``constants`` for the ``CONFIG`` register from a :class:`FixedParams`.

    Parameters
    ----------
    params : FixedParams or None
        ``None`` is the default parameter set.

    Returns
    -------
    dict
        ``{"CONFIG": {"log2_win_w": ..., "log2_win_h": ..., "fft_width": ...,
        "coef_width": ..., "grey_bits": ...}}``
    """
    if params is None:
        params = FixedParams()
    if not isinstance(params, FixedParams):
        raise TypeError(f"params={params!r} must be a FixedParams")
    return {"CONFIG": {"log2_win_w": ilog2(params.win_w), "log2_win_h": ilog2(params.win_h),
                       "fft_width": params.fft_width, "coef_width": params.coef_width,
                       "grey_bits": params.grey_bits, "decim_max": params.decim_max}}


class AxiLiteRegs(wiring.Component):
    """AXI4-Lite register slave built from a register map.

    Parameters
    ----------
    registers : sequence of Register
        The map (default :data:`rtl.spec.regmap.REGISTERS`, the map of the
        default parameters; :func:`rtl.spec.regmap.registers` gives it for
        others); offsets must be distinct and below ``2**addr_width``.
    addr_width : int
        Byte address width of ``awaddr``/``araddr``, 3 to 32.
    constants : dict or None
        ``{register: {field: value}}`` for read-only constants, e.g. the
        ``CONFIG`` fields (see :func:`config_constants`). Registers must be
        ``ro``; values must fit their fields.

    Attributes
    ----------
    s_axi : In(AxiLiteSignature(addr_width))
        The AXI4-Lite slave (see the module docstring).
    <register>_<field>, <register>_<field>_set, <register>_<field>_clr
        Field ports by access kind (see the module docstring).
    """

    def __init__(self, registers=REGISTERS, addr_width=ADDR_WIDTH, *, constants=None):
        registers = self._check_registers(registers)
        if not isinstance(addr_width, int) or isinstance(addr_width, bool):
            raise TypeError(f"addr_width={addr_width!r} must be an int")
        if not 3 <= addr_width <= 32:
            raise ValueError(f"addr_width={addr_width!r} must be from 3 to 32")
        for r in registers:
            if r.offset >= 1 << addr_width:
                raise ValueError(f"register {r.name} at {r.offset:#x} is outside the "
                                 f"{addr_width}-bit address space (addr_width={addr_width})")
        self._registers = registers
        self._addr_width = addr_width
        self._constants = self._check_constants(registers, constants)

        members = {"s_axi": In(AxiLiteSignature(addr_width))}
        self._ports = {}     # (register, field) -> port name
        for r in registers:
            for f in r.fields:
                base = f"{r.name}_{f.name}".lower()
                if r.access == "rw":
                    new = {base: Out(f.width, init=f.reset)}
                elif r.access == "ro":
                    new = {} if self._is_constant(r, f) else {base: In(f.width)}
                elif r.access == "w1c":
                    new = {base: Out(f.width, init=f.reset), base + "_set": In(f.width),
                           base + "_clr": Out(f.width)}
                else:
                    new = {base: Out(f.width)}
                for n in new:
                    if n in members:
                        raise ValueError(f"port name {n!r} of register {r.name} field {f.name} "
                                         f"is already taken (the bus or another field)")
                    if not _IDENT.match(n):
                        raise ValueError(f"register {r.name} field {f.name}: port name {n!r} "
                                         f"is not an identifier")
                members.update(new)
                if new:
                    self._ports[r.name, f.name] = base
        super().__init__(members)

    # -- validation ------------------------------------------------------------

    @staticmethod
    def _check_registers(registers):
        if isinstance(registers, (str, bytes)) or not hasattr(registers, "__iter__"):
            raise TypeError(f"registers={registers!r} must be a sequence of Register")
        registers = tuple(registers)
        if not registers:
            raise ValueError("registers=() is empty")
        names, offsets = set(), {}
        for r in registers:
            if not isinstance(r, Register):
                raise TypeError(f"register {r!r} is not a rtl.spec.regmap.Register")
            if not _IDENT.match(r.name):
                raise ValueError(f"register name {r.name!r} is not an identifier")
            if r.name in names:
                raise ValueError(f"register name {r.name!r} appears twice")
            names.add(r.name)
            if r.offset in offsets:
                raise ValueError(f"registers {offsets[r.offset]} and {r.name} share offset "
                                 f"{r.offset:#x}")
            offsets[r.offset] = r.name
            fields = set()
            for f in r.fields:
                if f.name in fields:
                    raise ValueError(f"register {r.name}: field name {f.name!r} appears twice")
                fields.add(f.name)
        return registers

    @staticmethod
    def _check_constants(registers, constants):
        if constants is None:
            return {}
        if not isinstance(constants, dict):
            raise TypeError(f"constants={constants!r} must be a dict of register -> "
                            f"{{field: value}}")
        by_name = {r.name: r for r in registers}
        out = {}
        for rname, fields in constants.items():
            if rname not in by_name:
                raise ValueError(f"constants: no register {rname!r} in the map")
            r = by_name[rname]
            if r.access != "ro":
                raise ValueError(f"constants: register {rname} is {r.access}, only ro "
                                 f"registers can be constants")
            if not isinstance(fields, dict):
                raise TypeError(f"constants[{rname!r}]={fields!r} must be a dict of "
                                f"field -> value")
            for fname, value in fields.items():
                try:
                    f = r.field(fname)
                except KeyError:
                    raise ValueError(f"constants: register {rname} has no field {fname!r}") \
                        from None
                if not isinstance(value, int) or isinstance(value, bool):
                    raise TypeError(f"constants: {rname}.{fname}={value!r} must be an int")
                if not 0 <= value < 1 << f.width:
                    raise ValueError(f"constants: {rname}.{fname}={value!r} does not fit "
                                     f"{f.width} bits")
                out[rname, fname] = value
        return out

    def _is_constant(self, reg, fld):
        return reg.access == "ro" and (reg.name in CONSTANT_REGISTERS or fld.reset != 0
                                       or (reg.name, fld.name) in self._constants)

    # -- introspection -----------------------------------------------------------

    @property
    def registers(self):
        return self._registers

    @property
    def addr_width(self):
        return self._addr_width

    def port_name(self, register, field):
        """Name of the field's port (the ``Out`` one for ``w1c``); ``None``
        for a constant."""
        return self._ports.get((register, field))

    def constant(self, register, field):
        """The value a constant field reads (``KeyError`` if not a constant)."""
        for r in self._registers:
            if r.name == register:
                f = r.field(field)
                if not self._is_constant(r, f):
                    raise KeyError(f"{register}.{field} is not a constant")
                return self._constants.get((register, field), f.reset)
        raise KeyError(f"no register {register!r}")

    # -- elaboration -----------------------------------------------------------

    def elaborate(self, platform):
        m = Module()
        bus = self.s_axi
        # AXI4-Lite addresses a word: the byte-lane bits are ignored
        mark_unused(m, "byte_lane", bus.awaddr[:2], bus.araddr[:2])

        # -- write channel: AW and W each park in a holding register
        aw_full = Signal()
        # the write address is decoded as it is accepted (one-hot, one bit a register)
        aw_hit = Signal(len(self._registers))
        w_full = Signal()
        w_data = Signal(32)
        w_strb = Signal(4)
        m.d.comb += [bus.awready.eq(~aw_full), bus.wready.eq(~w_full)]
        with m.If(bus.awvalid & ~aw_full):
            m.d.sync += aw_full.eq(1)
            with m.Switch(bus.awaddr[2:]):
                for i, r in enumerate(self._registers):
                    with m.Case(r.offset >> 2):
                        m.d.sync += aw_hit.eq(1 << i)
                with m.Default():
                    m.d.sync += aw_hit.eq(0)
        with m.If(bus.wvalid & ~w_full):
            m.d.sync += [w_full.eq(1), w_data.eq(bus.wdata), w_strb.eq(bus.wstrb)]

        do_write = Signal()
        m.d.comb += do_write.eq(aw_full & w_full & (~bus.bvalid | bus.bready))
        hit_any = Signal()
        byte_mask = Cat(w_strb[i].replicate(8) for i in range(4))
        wr_mask = Signal(32)     # the bits this write may change
        m.d.comb += wr_mask.eq(Mux(do_write, byte_mask, 0))
        with m.If(do_write):
            m.d.sync += [aw_full.eq(0), w_full.eq(0), bus.bvalid.eq(1),
                         bus.bresp.eq(Mux(hit_any, RESP_OKAY, RESP_SLVERR))]
        with m.Elif(bus.bready):
            m.d.sync += bus.bvalid.eq(0)

        m.d.comb += hit_any.eq(aw_hit.any())

        # -- per register: state and read-back word
        words = {}
        for i, r in enumerate(self._registers):
            lname = r.name.lower()
            parts = []      # (lsb, value) of what the register reads
            for f in sorted(r.fields, key=lambda f: f.lsb):
                sl = slice(f.lsb, f.lsb + f.width)
                pname = self._ports.get((r.name, f.name))
                port = None if pname is None else getattr(self, pname)
                if r.access in ("rw", "w1c", "wo"):
                    mask = Signal(f.width, name=f"wm_{lname}_{f.name}")
                    m.d.comb += mask.eq(Mux(aw_hit[i], wr_mask[sl], 0))
                    data = w_data[sl]
                if r.access == "rw":
                    m.d.sync += port.eq((port & ~mask) | (data & mask))
                    parts.append((f.lsb, port))
                elif r.access == "w1c":
                    setp = getattr(self, pname + "_set")
                    m.d.sync += [port.eq((port & ~(data & mask)) | setp),
                                 getattr(self, pname + "_clr").eq(data & mask)]
                    parts.append((f.lsb, port))
                elif r.access == "wo":
                    m.d.sync += port.eq(data & mask)
                elif port is None:
                    value = self._constants.get((r.name, f.name), f.reset)
                    parts.append((f.lsb, Const(value, f.width)))
                else:
                    parts.append((f.lsb, port))
            words[r.offset >> 2] = self._word(parts)

        # -- read channel: one response at a time, sampled at the AR handshake
        m.d.comb += bus.arready.eq(~bus.rvalid)
        with m.If(bus.arvalid & ~bus.rvalid):
            m.d.sync += bus.rvalid.eq(1)
            with m.Switch(bus.araddr[2:]):
                for index, word in words.items():
                    with m.Case(index):
                        m.d.sync += [bus.rdata.eq(word), bus.rresp.eq(RESP_OKAY)]
                with m.Default():
                    m.d.sync += [bus.rdata.eq(0), bus.rresp.eq(RESP_SLVERR)]
        with m.Elif(bus.rready):
            m.d.sync += bus.rvalid.eq(0)
        return m

    @staticmethod
    def _word(parts):
        """The 32-bit read-back value from ``(lsb, value)`` pairs, zeros
        between and above the fields."""
        pieces, pos = [], 0
        for lsb, value in parts:
            if lsb > pos:
                pieces.append(Const(0, lsb - pos))
            pieces.append(value)
            pos = lsb + len(value)
        if pos < 32:
            pieces.append(Const(0, 32 - pos))
        return Cat(*pieces)


class RegFileModel:
    """Transaction-level reference of :class:`AxiLiteRegs` for the tests.

    Parameters
    ----------
    regs : AxiLiteRegs
        The component whose map and constants to follow.

    Attributes
    ----------
    inputs : dict
        ``{(register, field): value}`` the ``ro`` input ports are driven with.
    """

    def __init__(self, regs):
        self._regs = regs
        self._by_word = {r.offset >> 2: r for r in regs.registers}
        self.state = {r.name: r.reset for r in regs.registers if r.access in ("rw", "w1c")}
        self.inputs = {}

    def register(self, addr):
        """The register at byte address ``addr`` (low two bits ignored), or None."""
        return self._by_word.get((addr % (1 << self._regs.addr_width)) >> 2)

    def write(self, addr, data, strb=0xF):
        """Apply a write; returns ``(resp, pulses)`` with ``pulses`` the word
        that fires on the ``wo`` ports or the ``w1c`` ``_clr`` ports (0 for
        other kinds)."""
        r = self.register(addr)
        if r is None:
            return RESP_SLVERR, 0
        bm = sum(0xFF << (8 * i) for i in range(4) if strb >> i & 1) & r.mask
        if r.access == "rw":
            self.state[r.name] = (self.state[r.name] & ~bm) | (data & bm)
        elif r.access == "w1c":
            self.state[r.name] &= ~(data & bm)
            return RESP_OKAY, data & bm
        elif r.access == "wo":
            return RESP_OKAY, data & bm
        return RESP_OKAY, 0

    def set_bits(self, name, word):
        """A pulse on the ``_set`` inputs of ``w1c`` register ``name``."""
        self.state[name] |= word & self._reg(name).mask

    def read(self, addr):
        """``(resp, data)`` of a read."""
        r = self.register(addr)
        if r is None:
            return RESP_SLVERR, 0
        if r.access == "wo":
            return RESP_OKAY, 0
        if r.access in ("rw", "w1c"):
            return RESP_OKAY, self.state[r.name]
        word = 0
        for f in r.fields:
            if self._regs.port_name(r.name, f.name) is None:
                v = self._regs.constant(r.name, f.name)
            else:
                v = self.inputs.get((r.name, f.name), 0)
            word |= (v & ((1 << f.width) - 1)) << f.lsb
        return RESP_OKAY, word

    def outputs(self):
        """``{port name: value}`` the ``rw`` and ``w1c`` field ports must show."""
        out = {}
        for r in self._regs.registers:
            if r.name in self.state:
                for f in r.fields:
                    out[self._regs.port_name(r.name, f.name)] = \
                        (self.state[r.name] & f.mask) >> f.lsb
        return out

    def _reg(self, name):
        for r in self._regs.registers:
            if r.name == name:
                return r
        raise KeyError(f"no register {name!r}")
