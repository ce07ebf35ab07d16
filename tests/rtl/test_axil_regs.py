# SPDX-License-Identifier: BSD-2-Clause
"""AXI4-Lite register slave in the Amaranth simulator: reset values, access
kinds, byte strobes, w1c priority, wo pulses, SLVERR, channel ordering and
back-pressure, against :class:`rtl.axil_regs.RegFileModel`."""

import random

import pytest
from amaranth.lib.wiring import In
from amaranth.sim import Simulator

from rtl.axil_regs import (RESP_OKAY, RESP_SLVERR, AxiLiteRegs, RegFileModel, config_constants)
from rtl.interfaces import AxiLiteSignature
from rtl.spec.regmap import ADDR_WIDTH, ID_VALUE, REGISTERS, Field, Register, by_name

CONST = config_constants()
#: Unmapped word addresses: holes in the map, just past it, the top of the window.
#: Unmapped words: two inside the map, the two after its last register, two far off.
_END = max(r.offset for r in REGISTERS) + 4
HOLES = (0x01C, 0x04C, _END, _END + 4, 0x800, 0xFFC)
assert not {r.offset for r in REGISTERS} & set(HOLES)
TIMEOUT = 64


def make():
    return AxiLiteRegs(constants=CONST)


class Bus:
    """Cycle-level AXI4-Lite master over a testbench context.

    ``drive(cycle)``, when set, is called before every clock (to pulse core
    inputs at a chosen clock); ``watch`` names ports recorded after every
    clock into ``trace``.
    """

    def __init__(self, dut, ctx, watch=(), prng=None):
        self.dut, self.ctx = dut, ctx
        self.cycle = 0
        self.watch = tuple(watch)
        self.trace = []
        self.drive = None
        self.prng = prng or random.Random(0)
        self.aw = len(self.p("awaddr"))
        for n in ("awvalid", "wvalid", "arvalid"):
            ctx.set(self.p(n), 0)
        ctx.set(self.p("bready"), 1)
        ctx.set(self.p("rready"), 1)

    def p(self, name):
        return getattr(self.dut.s_axi, name)

    def port(self, name):
        """A watched port: a field port, or ``s_axi.<name>`` of the bus."""
        if name.startswith("s_axi."):
            return self.p(name[len("s_axi."):])
        return getattr(self.dut, name)

    def get(self, name):
        return self.ctx.get(self.p(name))

    async def tick(self):
        if self.drive is not None:
            self.drive(self.cycle)
        await self.ctx.tick()
        self.cycle += 1
        self.trace.append({n: self.ctx.get(self.port(n)) for n in self.watch})

    async def idle(self, n):
        for _ in range(n):
            await self.tick()

    async def write(self, addr, data, strb=0xF, *, aw_delay=0, w_delay=0, b_stall=0):
        """One write; AW and W offered ``aw_delay``/``w_delay`` clocks after the
        start, BREADY held low ``b_stall`` clocks after BVALID rises.
        Returns BRESP."""
        ctx, prng = self.ctx, self.prng
        ctx.set(self.p("bready"), 0)
        aw_done = w_done = False
        t = 0
        while not (aw_done and w_done):
            assert t < TIMEOUT, f"write {addr:#x}: AW/W not accepted"
            awv = not aw_done and t >= aw_delay
            wv = not w_done and t >= w_delay
            # garbage on the payloads while not valid: must not be sampled
            ctx.set(self.p("awvalid"), awv)
            ctx.set(self.p("awaddr"), addr if awv else prng.randrange(1 << self.aw))
            ctx.set(self.p("wvalid"), wv)
            ctx.set(self.p("wdata"), data if wv else prng.randrange(1 << 32))
            ctx.set(self.p("wstrb"), strb if wv else prng.randrange(16))
            awr, wr = self.get("awready"), self.get("wready")
            await self.tick()
            aw_done |= awv and awr
            w_done |= wv and wr
            t += 1
        ctx.set(self.p("awvalid"), 0)
        ctx.set(self.p("wvalid"), 0)
        return await self._response("b", b_stall, lambda: self.get("bresp"))

    async def read(self, addr, *, ar_delay=0, r_stall=0):
        """One read; returns ``(rresp, rdata)``."""
        await self.idle(ar_delay)
        self.ctx.set(self.p("rready"), 0)
        self.ctx.set(self.p("araddr"), addr)
        self.ctx.set(self.p("arvalid"), 1)
        for t in range(TIMEOUT):
            ready = self.get("arready")
            await self.tick()
            if ready:
                break
        else:
            raise AssertionError(f"read {addr:#x}: AR not accepted")
        self.ctx.set(self.p("arvalid"), 0)
        self.ctx.set(self.p("araddr"), self.prng.randrange(1 << self.aw))
        return await self._response("r", r_stall, lambda: (self.get("rresp"), self.get("rdata")))

    async def _response(self, ch, stall, payload):
        """Wait for ``<ch>valid``, keep ``<ch>ready`` low ``stall`` clocks while
        checking the response holds, then take it."""
        valid, ready = ch + "valid", ch + "ready"
        for _ in range(TIMEOUT):
            if self.get(valid):
                break
            await self.tick()
        else:
            raise AssertionError(f"no {valid}")
        first = payload()
        for k in range(stall):
            await self.tick()
            assert self.get(valid), f"{valid} dropped after {k + 1} stalled clocks"
            assert payload() == first, f"{ch.upper()} response changed while stalled"
        self.ctx.set(self.p(ready), 1)
        await self.tick()
        assert not self.get(valid), f"{valid} still high after the handshake"
        return first


def simulate(bench, dut=None, **kw):
    dut = dut or make()
    out = {}

    async def tb(ctx):
        out["result"] = await bench(dut, Bus(dut, ctx, **kw), ctx)

    sim = Simulator(dut)
    sim.add_clock(1e-8)
    sim.add_testbench(tb)
    sim.run()
    return out["result"]


def expected_ports(dut, model, ctx):
    for name, want in model.outputs().items():
        got = ctx.get(getattr(dut, name))
        assert got == want, f"port {name}: {got:#x}, model {want:#x}"


# -- reset and read-back -----------------------------------------------------------


def test_reset_values_every_register_and_port():
    async def bench(dut, bus, ctx):
        model = RegFileModel(dut)
        expected_ports(dut, model, ctx)
        for r in REGISTERS:
            resp, data = await bus.read(r.offset)
            assert resp == RESP_OKAY, r.name
            assert data == model.read(r.offset)[1], f"{r.name}: {data:#010x}"
        return model

    simulate(bench)


def test_constants_id_and_config():
    async def bench(dut, bus, ctx):
        _, ident = await bus.read(0x000)
        _, cfg = await bus.read(0x004)
        return ident, cfg

    ident, cfg = simulate(bench)
    assert ident == ID_VALUE
    c = CONST["CONFIG"]
    assert cfg == c["log2_win_w"] | c["log2_win_h"] << 4 | c["fft_width"] << 8 \
        | c["coef_width"] << 14 | c["grey_bits"] << 21 | c["decim_max"] << 26
    assert cfg == 6 | 6 << 4 | 32 << 8 | 64 << 14 | 8 << 21 | 4 << 26


def test_every_address_decodes():
    """Every word of the window: mapped ones OKAY, the rest SLVERR with 0."""
    async def bench(dut, bus, ctx):
        out = {}
        for a in range(0, 1 << ADDR_WIDTH, 4):
            out[a] = await bus.read(a)
        return out

    got = simulate(bench)
    mapped = {r.offset for r in REGISTERS}
    for a, (resp, data) in got.items():
        if a in mapped:
            assert resp == RESP_OKAY, f"{a:#x}"
        else:
            assert (resp, data) == (RESP_SLVERR, 0), f"{a:#x}: {resp} {data:#x}"


def test_rw_read_back_full_words(rng):
    prng = random.Random(int(rng.integers(1 << 32)))
    values = {r.name: prng.randrange(1 << 32) for r in REGISTERS if r.access == "rw"}

    async def bench(dut, bus, ctx):
        model = RegFileModel(dut)
        for r in REGISTERS:
            if r.access == "rw":
                assert await bus.write(r.offset, values[r.name]) == RESP_OKAY
                model.write(r.offset, values[r.name])
        expected_ports(dut, model, ctx)
        for r in REGISTERS:
            if r.access == "rw":
                resp, data = await bus.read(r.offset)
                assert (resp, data) == (RESP_OKAY, values[r.name] & r.mask), r.name

    simulate(bench)


def test_ro_inputs_read_back_and_writes_ignored(rng):
    prng = random.Random(int(rng.integers(1 << 32)))

    async def bench(dut, bus, ctx):
        model = RegFileModel(dut)
        for r in REGISTERS:
            if r.access != "ro":
                continue
            for f in r.fields:
                port = dut.port_name(r.name, f.name)
                if port is not None:
                    v = prng.randrange(1 << f.width)
                    ctx.set(getattr(dut, port), v)
                    model.inputs[r.name, f.name] = v
        for r in REGISTERS:
            if r.access == "ro":
                assert await bus.write(r.offset, prng.randrange(1 << 32)) == RESP_OKAY
                resp, data = await bus.read(r.offset)
                assert (resp, data) == model.read(r.offset), r.name
        expected_ports(dut, model, ctx)

    simulate(bench)


def test_ro_input_sampled_at_read():
    """The value is the one on the port when AR is accepted, held while
    RREADY is low even though the input moves on."""
    async def bench(dut, bus, ctx):
        ctx.set(dut.frame_count_count, 1234)
        ctx.set(bus.p("rready"), 0)
        ctx.set(bus.p("araddr"), by_name("FRAME_COUNT").offset)
        ctx.set(bus.p("arvalid"), 1)
        await bus.tick()
        ctx.set(bus.p("arvalid"), 0)
        ctx.set(dut.frame_count_count, 99)
        await bus.idle(5)
        got = bus.get("rdata")
        ctx.set(bus.p("rready"), 1)
        await bus.tick()
        return got

    assert simulate(bench) == 1234


def test_unaligned_address_bits_are_ignored():
    async def bench(dut, bus, ctx):
        assert await bus.write(0x021, 0x0ABC_1234, strb=0b0010) == RESP_OKAY
        return [await bus.read(0x020 + k) for k in range(4)]

    got = simulate(bench)
    assert got == [(RESP_OKAY, 0x0000_1200)] * 4


# -- strobes ------------------------------------------------------------------------


@pytest.mark.parametrize("strb", range(16))
def test_strobes_rw(strb):
    r = by_name("BOX_SIZE")
    new = 0xFFFF_FFFF

    async def bench(dut, bus, ctx):
        assert await bus.write(r.offset, new, strb) == RESP_OKAY
        return (await bus.read(r.offset))[1], ctx.get(dut.box_size_w), ctx.get(dut.box_size_h), \
            ctx.get(dut.box_size_thickness)

    data, w, h, th = simulate(bench)
    bm = sum(0xFF << (8 * i) for i in range(4) if strb >> i & 1)
    want = (r.reset & ~bm) | (new & bm & r.mask)
    assert data == want, f"strb {strb:04b}: {data:#010x} != {want:#010x}"
    assert (w, h, th) == (want & 0xFFF, want >> 16 & 0xFFF, want >> 28 & 3)


@pytest.mark.parametrize("strb", [0b0000, 0b0001, 0b0010, 0b1110, 0b1111])
def test_strobes_w1c(strb):
    """Write-one-to-clear under byte strobes: a flag clears only when its byte's
    strobe is set and its bit of the written word is one."""
    r = by_name("FLAGS")
    data = 0x5A5A_5A5A

    async def bench(dut, bus, ctx):
        for f in r.fields:
            ctx.set(getattr(dut, f"flags_{f.name}_set"), 1)
        await bus.tick()
        for f in r.fields:
            ctx.set(getattr(dut, f"flags_{f.name}_set"), 0)
        before = (await bus.read(r.offset))[1]
        bus.watch = tuple(f"flags_{f.name}_clr" for f in r.fields)
        start = len(bus.trace)
        assert await bus.write(r.offset, data, strb) == RESP_OKAY
        await bus.idle(2)
        return before, (await bus.read(r.offset))[1], bus.trace[start:]

    def cleared(f):
        return bool(strb >> (f.lsb // 8) & 1 and data >> f.lsb & 1)

    before, after, trace = simulate(bench)
    every = sum(1 << f.lsb for f in r.fields)
    assert before == every
    assert after == every & ~sum(1 << f.lsb for f in r.fields if cleared(f))
    for f in r.fields:
        highs = sum(c[f"flags_{f.name}_clr"] for c in trace)
        assert highs == int(cleared(f)), f.name


@pytest.mark.parametrize("strb", [0b0000, 0b0001, 0b1110, 0b1111])
def test_strobes_wo(strb):
    r = by_name("COMMAND")
    names = [f"command_{f.name}" for f in r.fields]

    async def bench(dut, bus, ctx):
        bus.watch = tuple(names)
        assert await bus.write(r.offset, 0xFFFF_FFFF, strb) == RESP_OKAY
        await bus.idle(3)
        return bus.trace

    trace = simulate(bench)
    for n in names:
        assert sum(c[n] for c in trace) == (1 if strb & 1 else 0), n


# -- w1c and wo timing -----------------------------------------------------------------


def _clear_cycle(trace, name):
    """The index of the clock after which ``name`` fell."""
    for k in range(1, len(trace)):
        if trace[k - 1][name] and not trace[k][name]:
            return k
    return None


def test_w1c_set_wins_over_simultaneous_clear():
    port = "irq_status_frame_done"
    off = by_name("IRQ_STATUS").offset

    def run(pulse_at):
        async def bench(dut, bus, ctx):
            bus.watch = (port,)
            setp = getattr(dut, port + "_set")
            ctx.set(setp, 1)
            await bus.tick()
            ctx.set(setp, 0)
            start = bus.cycle
            if pulse_at is not None:
                bus.drive = lambda c: ctx.set(setp, int(c == start + pulse_at))
            assert await bus.write(off, 0b001) == RESP_OKAY
            await bus.idle(2)
            bus.drive = None
            return bus.trace[start - 1:], (await bus.read(off))[1]
        return simulate(bench)

    trace, final = run(None)
    k = _clear_cycle(trace, port)
    assert k is not None and final == 0, "the write must clear the bit"
    # the clear takes effect at the clock with index k (after the initial set clock)
    trace2, final2 = run(k - 1)
    assert all(c[port] for c in trace2[1:]), "a set in the clearing clock must win"
    assert final2 == 1
    # a set one clock earlier is cleared by the write; one later sets it again
    _, early = run(k - 2)
    assert early == 0
    _, late = run(k)
    assert late == 1


def test_w1c_clear_pulse_even_when_clear_or_set_again():
    """``_clr`` pulses for every written 1, also on a bit already 0 and on
    one set again in the same clock (the core clears its counters)."""
    async def bench(dut, bus, ctx):
        bus.watch = ("flags_framing_clr", "flags_framing", "s_axi.bvalid")
        ctx.set(dut.flags_framing_set, 1)
        assert await bus.write(0x03C, 1 << 6) == RESP_OKAY
        ctx.set(dut.flags_framing_set, 0)
        await bus.tick()
        assert await bus.write(0x03C, 1 << 6) == RESP_OKAY   # now a real clear
        assert await bus.write(0x03C, 1 << 6) == RESP_OKAY   # already 0
        await bus.idle(2)
        return bus.trace

    trace = simulate(bench)
    highs = [k for k, c in enumerate(trace) if c["flags_framing_clr"]]
    assert len(highs) == 3
    assert all(trace[k]["s_axi.bvalid"] for k in highs)
    assert trace[highs[0]]["flags_framing"] == 1 and trace[-1]["flags_framing"] == 0


def test_w1c_other_bits_untouched_and_zero_writes_nothing():
    async def bench(dut, bus, ctx):
        for n in ("frame_done", "h_done"):
            ctx.set(getattr(dut, f"irq_status_{n}_set"), 1)
        await bus.tick()
        for n in ("frame_done", "h_done"):
            ctx.set(getattr(dut, f"irq_status_{n}_set"), 0)
        await bus.write(0x014, 0)
        a = (await bus.read(0x014))[1]
        await bus.write(0x014, 0b100)
        b = (await bus.read(0x014))[1]
        return a, b, ctx.get(dut.irq_status_frame_done), ctx.get(dut.irq_status_h_done)

    assert simulate(bench) == (0b101, 0b001, 1, 0)


def test_wo_pulses_exactly_one_clock_and_reads_zero():
    r = by_name("COMMAND")
    names = [f"command_{f.name}" for f in r.fields]

    async def bench(dut, bus, ctx):
        bus.watch = tuple(names) + ("s_axi.bvalid",)
        assert await bus.write(r.offset, 0b1010, b_stall=5) == RESP_OKAY
        await bus.idle(4)
        trace = bus.trace
        return trace, await bus.read(r.offset)

    trace, rd = simulate(bench)
    assert rd == (RESP_OKAY, 0)
    for f, n in zip(r.fields, names):
        highs = [k for k, c in enumerate(trace) if c[n]]
        if 0b1010 >> f.lsb & 1:
            assert len(highs) == 1, f"{n} high at clocks {highs}"
            # the pulse comes with the response, not after the B handshake
            assert trace[highs[0]]["s_axi.bvalid"]
        else:
            assert highs == [], n


# -- SLVERR ---------------------------------------------------------------------------


@pytest.mark.parametrize("addr", HOLES)
def test_unknown_address_slverr(addr):
    async def bench(dut, bus, ctx):
        model = RegFileModel(dut)
        bus.watch = tuple(f"command_{f.name}" for f in by_name("COMMAND").fields) + tuple(
            f"{r.name.lower()}_{f.name}_clr" for r in REGISTERS if r.access == "w1c"
            for f in r.fields)
        wr = await bus.write(addr, 0xFFFF_FFFF)
        rd = await bus.read(addr)
        expected_ports(dut, model, ctx)
        assert not any(any(c.values()) for c in bus.trace), "a wo or _clr pulse fired"
        for r in REGISTERS:
            assert await bus.read(r.offset) == model.read(r.offset), r.name
        return wr, rd

    assert simulate(bench) == (RESP_SLVERR, (RESP_SLVERR, 0))


# -- channel ordering and back-pressure ---------------------------------------------------


@pytest.mark.parametrize("aw_delay,w_delay", [(0, 0), (0, 1), (0, 5), (1, 0), (6, 0), (3, 3)],
                         ids=["together", "aw1", "aw5", "w1", "w6", "late"])
def test_aw_w_order(aw_delay, w_delay):
    async def bench(dut, bus, ctx):
        resp = await bus.write(0x020, 0x0123_0456, aw_delay=aw_delay, w_delay=w_delay)
        return resp, await bus.read(0x020), ctx.get(dut.init_pos_x), ctx.get(dut.init_pos_y)

    assert simulate(bench) == (RESP_OKAY, (RESP_OKAY, 0x0123_0456), 0x0456, 0x123)


def test_write_waits_for_both_channels():
    """Only AW (or only W) for many clocks: nothing is written, no response."""
    async def bench(dut, bus, ctx):
        ctx.set(bus.p("bready"), 1)
        ctx.set(bus.p("awaddr"), 0x008)
        ctx.set(bus.p("awvalid"), 1)
        await bus.tick()
        ctx.set(bus.p("awvalid"), 0)
        for _ in range(10):
            await bus.tick()
            assert not bus.get("bvalid")
            assert not bus.get("awready"), "a second AW must wait"
        ctx.set(bus.p("wdata"), 0xF)
        ctx.set(bus.p("wstrb"), 0xF)
        ctx.set(bus.p("wvalid"), 1)
        await bus.tick()
        ctx.set(bus.p("wvalid"), 0)
        before = ctx.get(dut.control_operate)
        for _ in range(3):
            await bus.tick()
        return before, ctx.get(dut.control_operate)

    before, after = simulate(bench)
    assert before == 0 and after == 1


@pytest.mark.parametrize("stall", [1, 2, 17])
def test_backpressure_b_and_r(stall):
    async def bench(dut, bus, ctx):
        wr = await bus.write(0x034, 0xDEAD_BEEF, b_stall=stall)
        bad = await bus.write(0x01C, 1, b_stall=stall)
        rd = await bus.read(0x034, r_stall=stall)
        rbad = await bus.read(0x01C, r_stall=stall)
        return wr, bad, rd, rbad

    assert simulate(bench) == (RESP_OKAY, RESP_SLVERR, (RESP_OKAY, 0xDEAD_BEEF), (RESP_SLVERR, 0))


def test_second_write_waits_for_first_response():
    """While B is stalled, the next AW and W are taken but not executed."""
    async def bench(dut, bus, ctx):
        ctx.set(bus.p("bready"), 0)
        ctx.set(bus.p("wstrb"), 0xF)
        for addr, data in ((0x034, 1), (0x034, 2)):
            ctx.set(bus.p("awaddr"), addr)
            ctx.set(bus.p("wdata"), data)
            ctx.set(bus.p("awvalid"), 1)
            ctx.set(bus.p("wvalid"), 1)
            for _ in range(TIMEOUT):
                ready = bus.get("awready") and bus.get("wready")
                await bus.tick()
                if ready:
                    break
            ctx.set(bus.p("awvalid"), 0)
            ctx.set(bus.p("wvalid"), 0)
        await bus.idle(5)
        mid = ctx.get(dut.psr_threshold_value), bus.get("awready"), bus.get("bvalid")
        ctx.set(bus.p("bready"), 1)
        await bus.tick()
        # the first response left in that clock and the second write took its place
        end = ctx.get(dut.psr_threshold_value), bus.get("bvalid")
        await bus.tick()
        return mid, end, bus.get("bvalid")

    mid, end, last = simulate(bench)
    assert mid == (1, 0, 1)
    assert end == (2, 1)
    assert last == 0


def test_random_traffic_against_model(rng):
    """Random writes, reads and status pulses with random strobes, channel
    skew and stalls, compared with the model after every transaction."""
    prng = random.Random(int(rng.integers(1 << 32)))
    addrs = [r.offset for r in REGISTERS] + list(HOLES)
    w1c = [r for r in REGISTERS if r.access == "w1c"]

    async def bench(dut, bus, ctx):
        model = RegFileModel(dut)
        bus.prng = prng
        for i in range(250):
            addr = prng.choice(addrs) | prng.randrange(4)
            kind = prng.random()
            if kind < 0.45:
                data = prng.randrange(1 << 32)
                strb = prng.randrange(16)
                resp = await bus.write(addr, data, strb, aw_delay=prng.choice([0, 0, 1, 3]),
                                       w_delay=prng.choice([0, 0, 1, 4]),
                                       b_stall=prng.choice([0, 0, 1, 6]))
                assert resp == model.write(addr, data, strb)[0], f"op {i}: write {addr:#x}"
            elif kind < 0.85:
                got = await bus.read(addr, ar_delay=prng.choice([0, 1]),
                                     r_stall=prng.choice([0, 0, 2, 5]))
                assert got == model.read(addr), f"op {i}: read {addr:#x}: {got}"
            else:
                r = prng.choice(w1c)
                word = prng.randrange(1 << 32) & r.mask
                for f in r.fields:
                    ctx.set(getattr(dut, dut.port_name(r.name, f.name) + "_set"),
                            (word & f.mask) >> f.lsb)
                await bus.tick()
                for f in r.fields:
                    ctx.set(getattr(dut, dut.port_name(r.name, f.name) + "_set"), 0)
                model.set_bits(r.name, word)
            expected_ports(dut, model, ctx)

    simulate(bench)


# -- constructor checks --------------------------------------------------------------


def test_port_list():
    dut = make()
    names = set(dut.signature.members)
    axi = {"awaddr", "awvalid", "awready", "wdata", "wstrb", "wvalid", "wready", "bresp",
           "bvalid", "bready", "araddr", "arvalid", "arready", "rdata", "rresp", "rvalid",
           "rready"}
    assert set(dut.s_axi.signature.members) == axi
    assert dut.signature.members["s_axi"] == In(AxiLiteSignature(ADDR_WIDTH))
    assert not any(n.startswith("id_") or n.startswith("config_") for n in names)
    assert "control_operate" in names and "init_pos_x" in names
    assert "flags_framing_set" in names and "flags_framing" in names
    assert "command_soft_reset" in names and "status_busy" in names
    assert len(dut.s_axi.awaddr) == ADDR_WIDTH
    # every non-constant field has its port(s), and nothing else exists
    want = {"s_axi"}
    for r in REGISTERS:
        for f in r.fields:
            n = f"{r.name}_{f.name}".lower()
            if r.access == "ro" and r.name in ("ID", "CONFIG"):
                continue
            want.add(n)
            if r.access == "w1c":
                want |= {n + "_set", n + "_clr"}
    assert names == want


def test_default_config_reads_zero_without_constants():
    dut = AxiLiteRegs()
    assert dut.constant("CONFIG", "fft_width") == 0
    assert dut.constant("ID", "id") == ID_VALUE


def test_custom_map():
    regs = (Register("A", 0x0, "rw", (Field("x", 4, 4, 3),)),
            Register("B", 0x4, "ro", (Field("k", 0, 8, 0x5A), Field("v", 8, 8))),)
    dut = AxiLiteRegs(regs, addr_width=4)
    assert set(dut.signature.members) >= {"s_axi", "a_x", "b_v"}
    assert len(dut.s_axi.araddr) == 4
    assert "b_k" not in dut.signature.members        # non-zero reset: constant

    async def bench(dut, bus, ctx):
        ctx.set(dut.b_v, 0x77)
        return await bus.read(0x4), await bus.read(0x0), await bus.read(0x8)

    out = {}

    async def tb(ctx):
        out["r"] = await bench(dut, Bus(dut, ctx), ctx)

    sim = Simulator(dut)
    sim.add_clock(1e-8)
    sim.add_testbench(tb)
    sim.run()
    assert out["r"] == ((RESP_OKAY, 0x775A), (RESP_OKAY, 0x30), (RESP_SLVERR, 0))


@pytest.mark.parametrize("kwargs,exc,text", [
    (dict(registers=()), ValueError, "empty"),
    (dict(registers=[1]), TypeError, "1"),
    (dict(registers="ID"), TypeError, "ID"),
    (dict(addr_width=2), ValueError, "addr_width=2"),
    (dict(addr_width="12"), TypeError, "'12'"),
    (dict(addr_width=6), ValueError, "addr_width=6"),
    (dict(constants=[1]), TypeError, "[1]"),
    (dict(constants={"NOPE": {}}), ValueError, "NOPE"),
    (dict(constants={"CONTROL": {"operate": 1}}), ValueError, "CONTROL"),
    (dict(constants={"CONFIG": {"nope": 1}}), ValueError, "nope"),
    (dict(constants={"CONFIG": {"fft_width": 64}}), ValueError, "fft_width=64"),
    (dict(constants={"CONFIG": {"fft_width": "32"}}), TypeError, "'32'"),
    (dict(constants={"CONFIG": 5}), TypeError, "5"),
])
def test_constructor_validation(kwargs, exc, text):
    with pytest.raises(exc) as e:
        AxiLiteRegs(**kwargs)
    assert text in str(e.value)


def test_port_name_collisions_rejected():
    regs = (Register("A_B", 0x0, "rw", (Field("c", 0, 1),)),
            Register("A", 0x4, "rw", (Field("b_c", 0, 1),)))
    with pytest.raises(ValueError, match="a_b_c"):
        AxiLiteRegs(regs)
    regs = (Register("S", 0x0, "rw", (Field("axi", 0, 1),)),)
    with pytest.raises(ValueError, match="'s_axi'"):
        AxiLiteRegs(regs)
    regs = (Register("A", 0x0, "rw", (Field("x", 0, 1),)), Register("A", 0x4, "rw", ()))
    with pytest.raises(ValueError, match="'A'"):
        AxiLiteRegs(regs)
