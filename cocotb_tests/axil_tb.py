# SPDX-License-Identifier: BSD-2-Clause
"""cocotb regression of the emitted :class:`rtl.axil_regs.AxiLiteRegs` driven
by cocotbext-axi's ``AxiLiteMaster``, checked against
:class:`rtl.axil_regs.RegFileModel`.

cocotbext-axi reports the response of ``write()``/``read()`` as ``.resp`` (an
``AxiResp``) of the returned ``AxiLiteWriteResp``/``AxiLiteReadResp``; it does
not raise on SLVERR. Byte strobes come from the byte address and length of
``write()`` (contiguous lanes only), and the low address bits go out on
``awaddr`` unchanged. Pause generators on its channels hold ``*valid`` (AW,
W, AR) or ``bready``/``rready`` low, which gives AW/W skew and B/R
back-pressure.

Parameters arrive in ``COCOTB_PARAMS``: seed, constants (as given to the
component).
"""

import contextlib
import random

import cocotb
from cocotb.clock import Clock
from cocotb.triggers import ClockCycles, ReadOnly, RisingEdge
from cocotbext.axi import AxiLiteBus, AxiLiteMaster, AxiResp

from rtl.flow.simulators import cocotb_params
from cocotb_tests.tbutil import pauses
from rtl.axil_regs import AxiLiteRegs, RegFileModel
from rtl.spec.regmap import ADDR_WIDTH, REGISTERS, by_name

#: Prefix of the slave's interface ``s_axi`` in the emitted Verilog (members
#: ``s_axi__<name>``; cocotbext-axi joins prefix and signal with ``_``).
BUS = "s_axi_"

P = cocotb_params()
SEED = P.get("seed", 1)
CONSTANTS = P.get("constants", {})
#: Unmapped word addresses: holes in the map, past its end, the top of the window.
#: Unmapped words: two inside the map, the two after its last register, two far off.
_END = max(r.offset for r in REGISTERS) + 4
HOLES = (0x01C, 0x04C, _END, _END + 4, 0x400, 0xFFC)
assert not {r.offset for r in REGISTERS} & set(HOLES)


@contextlib.contextmanager
def seed_on_failure(seed):
    """Name the seed in any assertion failure raised inside."""
    try:
        yield
    except AssertionError as e:
        raise AssertionError(f"{e}  [random seed {seed}]") from e


def pause_gen(kind, prng):
    """The shared patterns (``tbutil.pauses``): 40 % random, bursts of 5 and pauses of 9."""
    return pauses(kind, prng, p=0.4, bursty=(5, 9))


class AxilTB:
    def __init__(self, dut, seed):
        self.dut = dut
        self.seed = seed
        self.prng = random.Random(seed)
        self.regs = AxiLiteRegs(constants=CONSTANTS)
        self.model = RegFileModel(self.regs)
        cocotb.start_soon(Clock(dut.clk, 10, unit="ns").start())
        self.master = AxiLiteMaster(AxiLiteBus.from_prefix(dut, BUS), dut.clk, dut.rst)
        self.cycle = 0
        self.pulses = []          # (cycle, register, word) of every wo / w1c _clr pulse seen
        self.w1c_low = []         # (cycle, port) where a watched w1c port read 0
        self.watch_w1c = set()
        self._in_ports = []
        for r in REGISTERS:
            for f in r.fields:
                name = self.regs.port_name(r.name, f.name)
                if r.access == "w1c":
                    self._in_ports.append(name + "_set")
                elif r.access == "ro" and name is not None:
                    self._in_ports.append(name)

    def port(self, name):
        return getattr(self.dut, name)

    async def reset(self):
        self.dut.rst.value = 1
        for n in self._in_ports:
            self.port(n).value = 0
        await ClockCycles(self.dut.clk, 4)
        self.dut.rst.value = 0
        cocotb.start_soon(self._monitor())
        await RisingEdge(self.dut.clk)

    async def _monitor(self):
        pulsed = [(r, "" if r.access == "wo" else "_clr") for r in REGISTERS
                  if r.access in ("wo", "w1c")]
        while True:
            await RisingEdge(self.dut.clk)
            await ReadOnly()
            self.cycle += 1
            for r, suffix in pulsed:
                word = 0
                for f in r.fields:
                    port = self.port(self.regs.port_name(r.name, f.name) + suffix)
                    word |= int(port.value) << f.lsb
                if word:
                    self.pulses.append((self.cycle, r.name, word))
            for n in self.watch_w1c:
                if not int(self.port(n).value):
                    self.w1c_low.append((self.cycle, n))

    # -- bus operations checked against the model ---------------------------------

    async def write(self, addr, data, strb=0xF):
        """Write the contiguous byte lanes of ``strb`` and check the response."""
        lanes = [i for i in range(4) if strb >> i & 1]
        assert lanes == list(range(lanes[0], lanes[-1] + 1)), f"strobe {strb:04b} not contiguous"
        raw = data.to_bytes(4, "little")[lanes[0]:lanes[-1] + 1]
        first = self.cycle
        res = await self.master.write((addr & ~3) + lanes[0], raw)
        want, pulses = self.model.write(addr, data, strb)
        assert int(res.resp) == want, \
            f"write {addr:#05x} = {data:#010x} strb {strb:04b}: resp {res.resp!r}, want {want}"
        await self.check_pulses(addr, pulses, first)
        return res

    async def check_pulses(self, addr, word, first):
        r = self.model.register(addr)
        await RisingEdge(self.dut.clk)   # the monitor has seen the clock of the response
        seen = [(c, w) for c, n, w in self.pulses if c > first]
        self.pulses = []
        if word:
            assert len(seen) == 1 and seen[0][1] == word, \
                f"{r.name}: pulses {seen}, want one clock of {word:#x}"
        else:
            assert seen == [], f"write {addr:#05x}: unexpected pulses {seen}"

    async def read(self, addr):
        res = await self.master.read(addr, 4)
        got = (int(res.resp), int.from_bytes(res.data, "little"))
        want = self.model.read(addr)
        assert got == want, f"read {addr:#05x}: (resp, data) {got[0]}, {got[1]:#010x}; " \
                            f"want {want[0]}, {want[1]:#010x}"
        return got

    async def pulse_set(self, name, word):
        """One clock of ``word`` on the ``_set`` inputs of w1c register ``name``."""
        r = by_name(name)
        await RisingEdge(self.dut.clk)
        for f in r.fields:
            self.port(self.regs.port_name(name, f.name) + "_set").value = (word & f.mask) >> f.lsb
        await RisingEdge(self.dut.clk)
        for f in r.fields:
            self.port(self.regs.port_name(name, f.name) + "_set").value = 0
        self.model.set_bits(name, word)

    def drive_ro(self, name, word):
        r = by_name(name)
        for f in r.fields:
            port = self.regs.port_name(name, f.name)
            if port is not None:
                v = (word & f.mask) >> f.lsb
                self.port(port).value = v
                self.model.inputs[name, f.name] = v

    async def check_ports(self):
        await ReadOnly()
        for name, want in self.model.outputs().items():
            got = int(self.port(name).value)
            assert got == want, f"port {name} = {got:#x}, model {want:#x}"
        await RisingEdge(self.dut.clk)

    async def check_all(self):
        for r in REGISTERS:
            await self.read(r.offset)
        await self.check_ports()

    def set_pauses(self, aw, w, b, ar, r):
        wi, ri = self.master.write_if, self.master.read_if
        for ch, kind in ((wi.aw_channel, aw), (wi.w_channel, w), (wi.b_channel, b),
                         (ri.ar_channel, ar), (ri.r_channel, r)):
            ch.set_pause_generator(pause_gen(kind, self.prng))


async def start(dut, tag):
    """A reset TB whose generator is seeded from the run's seed and ``tag``
    (string seeds are hashed deterministically by :mod:`random`)."""
    seed = f"{SEED}:{tag}"
    dut._log.info("random seed %r", seed)
    tb = AxilTB(dut, seed)
    await tb.reset()
    return tb


@cocotb.test()
async def reset_values(dut):
    tb = await start(dut, "reset")
    with seed_on_failure(tb.seed):
        await tb.check_all()
        assert tb.model.read(0)[1] == 0x4D4F5334


@cocotb.test()
async def every_register_by_access_kind(dut):
    """Every register: write a random word, read back, per its access kind."""
    tb = await start(dut, "every")
    prng = tb.prng
    with seed_on_failure(tb.seed):
        for rnd in range(3):
            for r in REGISTERS:
                if r.access == "ro":
                    tb.drive_ro(r.name, prng.randrange(1 << 32))
                elif r.access == "w1c":
                    await tb.pulse_set(r.name, prng.randrange(1 << 32))
                    await tb.read(r.offset)
                await tb.write(r.offset, prng.randrange(1 << 32))
                await tb.read(r.offset)
            await tb.check_all()
        # full-scale patterns
        for word in (0xFFFF_FFFF, 0, 0xAAAA_AAAA, 0x5555_5555):
            for r in REGISTERS:
                if r.access == "ro":
                    tb.drive_ro(r.name, word)
                await tb.write(r.offset, word)
                await tb.read(r.offset)
        await tb.check_all()


@cocotb.test()
async def bad_addresses_slverr(dut):
    tb = await start(dut, "bad")
    prng = tb.prng
    mapped = {r.offset for r in REGISTERS}
    holes = list(HOLES) + [a for a in (prng.randrange(1 << ADDR_WIDTH) & ~3 for _ in range(40))
                           if a not in mapped]
    with seed_on_failure(tb.seed):
        for a in holes:
            res = await tb.master.write(a, prng.randrange(1 << 32).to_bytes(4, "little"))
            assert res.resp == AxiResp.SLVERR, f"write {a:#05x}: {res.resp!r}"
            rd = await tb.master.read(a, 4)
            assert rd.resp == AxiResp.SLVERR, f"read {a:#05x}: {rd.resp!r}"
            assert rd.data == bytes(4), f"read {a:#05x}: data {rd.data.hex()}"
        # and the same through the model-checked path, with the map intact afterwards
        for a in holes[:8]:
            await tb.write(a, 0xFFFF_FFFF)
            await tb.read(a)
        await tb.check_all()
        ok = await tb.master.read(0x000, 4)
        assert ok.resp == AxiResp.OKAY


@cocotb.test()
async def byte_strobes(dut):
    """Every contiguous strobe on every writable register (rw, w1c, wo)."""
    tb = await start(dut, "strobes")
    prng = tb.prng
    strobes = [sum(1 << i for i in range(lo, hi + 1)) for lo in range(4) for hi in range(lo, 4)]
    with seed_on_failure(tb.seed):
        for r in REGISTERS:
            if r.access == "ro":
                continue
            for strb in strobes:
                if r.access == "w1c":
                    await tb.pulse_set(r.name, 0xFFFF_FFFF)
                await tb.write(r.offset, prng.randrange(1 << 32), strb)
                await tb.read(r.offset)
        await tb.check_all()


@cocotb.test()
async def w1c_set_wins_over_clear(dut):
    """With the set input held high, a clearing write never lets the bit drop
    (the monitor samples it every clock)."""
    tb = await start(dut, "w1c")
    off = by_name("IRQ_STATUS").offset
    with seed_on_failure(tb.seed):
        port = "irq_status_frame_done"
        await RisingEdge(dut.clk)
        tb.port(port + "_set").value = 1
        await ClockCycles(dut.clk, 2)
        tb.watch_w1c = {port}
        for _ in range(3):
            res = await tb.master.write(off, (0x7).to_bytes(4, "little"))
            assert res.resp == AxiResp.OKAY
        await ClockCycles(dut.clk, 2)
        tb.watch_w1c = set()
        assert tb.w1c_low == [], f"the bit dropped at clocks {tb.w1c_low}"
        tb.port(port + "_set").value = 0
        await RisingEdge(dut.clk)
        tb.model.set_bits("IRQ_STATUS", 1)
        await tb.write(off, 0x1)
        await tb.read(off)
        assert tb.model.read(off)[1] == 0


@cocotb.test()
@cocotb.parametrize(pattern=[("random", "none", "random", "random", "random"),
                             ("none", "bursty", "bursty", "none", "bursty"),
                             ("bursty", "random", "none", "bursty", "none")])
async def random_traffic_with_pauses(dut, pattern):
    """Random reads, writes (random contiguous strobes, unaligned byte
    addresses) and status pulses with AW/W skew and B/R back-pressure."""
    tb = await start(dut, "traffic:" + ",".join(pattern))
    prng = tb.prng
    tb.set_pauses(*pattern)
    addrs = [r.offset for r in REGISTERS] + list(HOLES)
    w1c = [r.name for r in REGISTERS if r.access == "w1c"]
    ro = [r.name for r in REGISTERS if r.access == "ro"]
    with seed_on_failure(tb.seed):
        for _ in range(120):
            x = prng.random()
            addr = prng.choice(addrs)
            if x < 0.45:
                lo = prng.randrange(4)
                hi = prng.randrange(lo, 4)
                await tb.write(addr, prng.randrange(1 << 32),
                               sum(1 << i for i in range(lo, hi + 1)))
            elif x < 0.85:
                await tb.read(addr)
            elif x < 0.93:
                await tb.pulse_set(prng.choice(w1c), prng.randrange(1 << 32))
            else:
                tb.drive_ro(prng.choice(ro), prng.randrange(1 << 32))
        await tb.check_all()


@cocotb.test()
async def concurrent_reads_and_writes(dut):
    """Reads and writes in flight together on the independent channels: a
    writer owns the rw registers, a reader checks the ro ones meanwhile."""
    tb = await start(dut, "concurrent")
    prng = tb.prng
    tb.set_pauses("random", "random", "random", "random", "random")
    rw = [r for r in REGISTERS if r.access == "rw"]
    ro = [r for r in REGISTERS if r.access == "ro"]
    with seed_on_failure(tb.seed):
        for r in ro:
            tb.drive_ro(r.name, prng.randrange(1 << 32))
        written = {}

        async def writer():
            for _ in range(60):
                r = prng.choice(rw)
                v = prng.randrange(1 << 32)
                res = await tb.master.write(r.offset, v.to_bytes(4, "little"))
                assert res.resp == AxiResp.OKAY
                written[r.name] = v & r.mask
                tb.model.write(r.offset, v)

        async def reader():
            for _ in range(60):
                r = prng.choice(ro)
                await tb.read(r.offset)

        w = cocotb.start_soon(writer())
        rd = cocotb.start_soon(reader())
        await w
        await rd
        for name, v in written.items():
            assert tb.model.read(by_name(name).offset)[1] == v
        await tb.check_all()
