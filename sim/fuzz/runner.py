# SPDX-License-Identifier: BSD-2-Clause
"""One fuzz program on the C++ harness, observed and checked.

:class:`Runner` streams the program's frames from clock 0 and carries out
its ops at their times; meanwhile it is the observer:

* an interrupt handler (every cause kept enabled in IRQ_ENABLE) reads
  IRQ_STATUS, FLAGS, POSITION and FRAME_SIZE the clock the interrupt rises
  and clears what it read, so that every answer and flag is seen once;
* a poll every :data:`POLL` clocks reads FRAME_SIZE, STATUS, POSITION,
  STATUS, FRAME_SIZE (STATUS.busy low answers start_at_init; an idle core's
  POSITION must lie in FRAME_SIZE);
* every register access goes through :meth:`Runner.read` and
  :meth:`Runner.write`, which log the register values, positions and sizes
  with their clocks and tell the :class:`~sim.fuzz.ledger.Ledger` about
  commands and answers, whoever made the access (program, handler, driver).

After the ops comes the drain (clean video, no new commands, until every
command is answered or :func:`drain_bound` clocks passed: then it is a
hang), the clean re-initialisation (:mod:`sim.fuzz.clean`) and the checks of
the whole run (:mod:`sim.fuzz.session`).
"""

import numpy as np

from rtl.spec import layout
from rtl.spec.params import FixedParams
from rtl.spec.regmap import by_name, registers
from sim.cosim.cxx_sim import TIMEOUT, CxxSim
from sw_ps import driver, regs
from sw_ps.ops import BramRead, BramWrite, DriverError, RegRead, RegWrite, WaitIrq
from . import program as P
from .ledger import Ledger
from .video import frame_beats, rgb_beats
from .video_check import delivery

__all__ = ["Runner", "Hang", "POLL", "T_BUSY", "drain_bound", "patch_addrs"]

#: Clocks between two polls of STATUS/POSITION/FRAME_SIZE.
POLL = 512
#: Clocks an AXI4-Lite transaction may take before it counts as a bus hang.
AXIL_TIMEOUT = 1000
#: Longest the core may legitimately keep a command waiting with the video
#: flowing: a tracking pass with update (about 225 k clocks, docs/core.md),
#: a derive (about 160 k) and a patch copy, with margin.
T_BUSY = 600_000
#: Good frames the drain waits beyond T_BUSY (one may be of unknown height).
N_GOOD = 3
#: Clocks between a STATUS read showing busy and a BRAM write that must be
#: refused: the core's busy crosses into the BRAM clock domain through two
#: flip-flops (rtl/coef_store.py).
_SYNC_CLOCKS = 4
#: Keep at least this many beats queued in the source (exact frame timing).
_LOW_WATER = 8192
#: Drain and clean frames' blanking (clocks before each line, and per frame).
_H_IDLE, _V_IDLE = 4, 1000
_CAUSES = regs.FIELDS["IRQ_STATUS"]
_DONE = ("frame_done", "patch_done", "h_done")
_RW = tuple(n for n, a in regs.ACCESS.items() if a == "rw")


class Hang(Exception):
    """The design stopped answering (bus time-out, video never taken)."""


def drain_bound(w, h):
    """Clocks the drain waits for the answers, with ``w x h`` frames."""
    return T_BUSY + (N_GOOD + 2) * P.frame_clocks(P.FrameSpec(w, h, _H_IDLE, _V_IDLE))


def patch_addrs(params):
    """Byte addresses of the patch's words, as the layout reads them (the
    layout stays written in one place, :func:`rtl.spec.layout.patch_from_words`)."""
    addrs = []
    layout.patch_from_words(lambda a: addrs.append(a) or 0, params)
    return sorted(set(addrs))


def _strobe_mask(strb):
    return sum(0xFF << (8 * i) for i in range(4) if strb >> i & 1)


class Runner:
    """Run and observe one :class:`~sim.fuzz.program.Program`.

    Parameters
    ----------
    program : Program
    library : ctypes.CDLL
        The loaded harness (:func:`sim.cosim.cxx_sim.load_library`).
    params : FixedParams
    """

    def __init__(self, program, library, params=None):
        self.prog = program
        self.params = params or FixedParams()
        self.sim = CxxSim(program.clean.w, program.clean.h, library=library)
        self.ledger = Ledger()
        self.resets = []               # hard resets: clocks and beat counts
        regmap = registers(self.params)
        self.reset_words = {n: by_name(n, regmap).reset for n in _RW}
        self.timeline = {n: [(0, w)] for n, w in self.reset_words.items()}   # (clock, word)
        self.box_ok = [(0, 1)]         # (clock, value) of the top level's box gate
        self.positions = [(0, 0, 0)]   # (clock, x, y): POSITION read, (0, 0) at resets
        self.init_raw = []             # (clock, x, y) INIT_POS written
        self.pos_obs = []              # (clock, x, y, kind[, w, h]) for the coordinate checks
        self.sizes = []                # (clock, w, h) FRAME_SIZE read
        self.events = []               # (clock, name): interrupt causes and flags newly seen
        self.failures = []             # (category, message)
        self.pinned = {}               # input beat index -> BoxChoice (clean phase)
        self.counts = dict(ops=0, bram_checked=0, polls=0, isr=0)
        self.irq_seen, self.flags_seen = set(), set()
        self.isr_on = True
        self.frames = list(program.frames)
        # the harness's source sends its first beat ever at once: the first
        # frame's idle clocks are kept by queueing it that much later
        self.video_start = self.frames[0].vidle if self.frames else 0
        self.frames_pushed = 0
        self.auto_feed = "program"
        self.in_data, self.in_flags, self.n_pushed = [], [], 0
        self.out_data, self.out_flags = [], []
        self.sink_p, self.sink_seed = program.sink_p, program.seed
        self.last_poll = 0
        self.last_coef_write = -10 ** 9
        self.clean_feed = None
        self.stream_errors_at_reset = 0
        self.reads = []                # (clock, reg, fields) of the program's Read ops
        self.bram_reads = []           # (clock, port, addrs, words) of its BRAM reads
        self.cmd_log = []              # (clock, COMMAND bits, beats inside the design)
        self.t_drain = None
        self.frame_count = None        # FRAME_COUNT at the end
        self.patch_end = patch_addrs(self.params)[-1]

    # -- failures
    def fail(self, cat, msg):
        self.failures.append((cat, f"clock {self.cycle}: {msg}"))

    @property
    def cycle(self):
        return self.sim.cycles

    # -- the video source and sink ------------------------------------------------------
    def push(self, data, flags, idle, choice=None):
        """Queue beats; ``choice`` pins the box of the frame that starts with them."""
        if choice is not None:
            self.pinned[self.n_pushed] = choice
        self.sim.push_beats(data, flags, idle)
        self.in_data.append(data)
        self.in_flags.append(flags)
        self.n_pushed += len(flags)
        self.frames_pushed += 1

    def push_frame(self, rgb, choice=None, hidle=_H_IDLE, vidle=_V_IDLE):
        self.push(*rgb_beats(rgb, hidle, vidle), choice=choice)

    def _drain_frame(self):
        c = self.prog.clean
        return P.FrameSpec(c.w, c.h, _H_IDLE, _V_IDLE, seed=self.prog.seed * 1000 + 999)

    def feed(self):
        """Keep the source ahead of the video (program frames, then drain frames)."""
        if self.auto_feed is None:
            return
        c = self.sim.counters()
        if self.frames_pushed == 0 and c["cycles"] < self.video_start:
            return
        while c["source_queued"] < _LOW_WATER:
            if self.auto_feed == "program" and self.frames:
                self.push(*frame_beats(self.frames.pop(0)))
            elif self.auto_feed == "drain":
                self.push(*frame_beats(self._drain_frame()))
            else:
                break
            c = self.sim.counters()
        if c["sink_pending"] > 1 << 20:
            self.take_output()

    def take_output(self):
        d, f = self.sim.take_beats()
        self.out_data.append(d)
        self.out_flags.append(f)

    def set_sink(self, p):
        self.sim.sink_ready(p, self.sink_seed)
        self.sink_seed += 1

    # -- clocks -------------------------------------------------------------------------
    def advance(self, n):
        """``n`` clocks with the video flowing, the interrupt served, polls on time."""
        end = self.cycle + n
        while True:
            now = self.cycle
            if now >= end:
                return
            self.feed()
            step = max(1, min(end - now, POLL - (now - self.last_poll)))
            if self.frames_pushed == 0 and now < self.video_start:
                step = min(step, self.video_start - now)
            self.sim.run(step, irq=self.isr_on)
            if self.isr_on and self.sim.irq():
                self.service()
            if self.cycle - self.last_poll >= POLL:
                self.poll()

    # -- AXI4-Lite ------------------------------------------------------------------------
    def _rd(self, addr):
        word, resp = self.sim.axil_read(addr, AXIL_TIMEOUT)
        if resp == TIMEOUT:
            raise Hang(f"AXI4-Lite read of {addr:#x}: no response within {AXIL_TIMEOUT} clocks")
        return word, resp

    def _wr(self, addr, word, strb=0xF):
        resp = self.sim.axil_write(addr, word, strb, AXIL_TIMEOUT)
        if resp == TIMEOUT:
            raise Hang(f"AXI4-Lite write of {addr:#x}: no response within {AXIL_TIMEOUT} clocks")
        return resp

    def read(self, reg):
        """Read register ``reg``; returns its fields, logged and accounted."""
        t0 = self.cycle
        word, resp = self._rd(regs.offset(reg))
        if resp != 0:
            self.fail("bus", f"read of {reg}: response {resp}, not OKAY")
        f = regs.unpack(reg, word)
        self._observe(reg, f, t0)
        return f

    def _observe(self, reg, f, t0):
        if reg == "IRQ_STATUS":
            for c in _CAUSES:
                if f[c] and c not in self.irq_seen:
                    self.irq_seen.add(c)
                    self.events.append((t0, c))
                    self.ledger.event(t0, c)
        elif reg == "FLAGS":
            for k, v in f.items():
                if v and k not in self.flags_seen:
                    self.flags_seen.add(k)
                    self.events.append((t0, k))
                    self._check_refusal(t0, k)
        elif reg == "POSITION":
            self.positions.append((t0, f["x"], f["y"]))
            self.pos_obs.append((t0, f["x"], f["y"], "any"))
        elif reg == "FRAME_SIZE":
            self.sizes.append((t0, f["width"], f["height"]))
        elif reg == "STATUS" and not f["busy"]:
            self._si_answered = self.ledger.busy_low(t0) or self._si_answered
        return f

    _si_answered = ()

    def _check_refusal(self, t, flag):
        if flag == "ps_write_refused" and t - self.last_coef_write > 256:
            self.fail("bram", "FLAGS.ps_write_refused without a PS write to A/B")

    def write(self, reg, word, strb=0xF):
        """Write register ``reg`` (whole ``word``, byte strobes ``strb``), accounted."""
        resp = self._wr(regs.offset(reg), word, strb)
        t = self.cycle
        if resp != 0:
            self.fail("bus", f"write of {reg}: response {resp}, not OKAY")
        eff = word & _strobe_mask(strb)
        if reg == "COMMAND":
            bits = regs.unpack("COMMAND", eff)
            self.ledger.command(t, bits)
            c = self.sim.counters()
            self.cmd_log.append((t, bits, c["beats_in"] - c["beats_out"]))
            if bits["soft_reset"]:
                self.box_ok.append((t, 0))
                self.positions.append((t, 0, 0))
            elif bits["start_at_init"]:
                self.box_ok.append((t, 1))
        elif reg in ("IRQ_STATUS", "FLAGS"):
            seen = self.irq_seen if reg == "IRQ_STATUS" else self.flags_seen
            seen -= {k for k, v in regs.unpack(reg, eff).items() if v}
        if regs.ACCESS[reg] == "rw":
            back, _ = self._rd(regs.offset(reg))
            self.timeline[reg].append((t, back))
            if reg == "CONTROL":
                self.ledger.control(t, regs.unpack("CONTROL", back)["operate"])
            elif reg == "INIT_POS":
                f = regs.unpack("INIT_POS", back)
                self.init_raw.append((t, f["x"], f["y"]))

    # -- the observer -------------------------------------------------------------------------
    def service(self):
        """The interrupt handler: read and clear every cause and flag."""
        st = self.read("IRQ_STATUS")
        if not any(st.values()):
            return
        self.counts["isr"] += 1
        fl = self.read("FLAGS")
        t = self.cycle
        pos = self.read("POSITION")
        self.read("FRAME_SIZE")
        if st["frame_done"] or fl["pos_clamped"]:
            self.pos_obs.append((t, pos["x"], pos["y"], "result"))
        self.write("IRQ_STATUS", regs.pack("IRQ_STATUS", {c: 1 for c in _CAUSES if st[c]}))
        if any(fl.values()):
            self.write("FLAGS", regs.pack("FLAGS", {k: 1 for k, v in fl.items() if v}))

    def poll(self):
        """FRAME_SIZE, STATUS, POSITION, STATUS, FRAME_SIZE: busy low answers
        start_at_init; an idle core's position lies in the frame."""
        self.counts["polls"] += 1
        self._si_answered = []
        n_ev = len(self.events)
        fs0 = self.read("FRAME_SIZE")
        st0 = self.read("STATUS")
        si = self._si_answered
        pos = self.read("POSITION")
        st1 = self.read("STATUS")
        fs1 = self.read("FRAME_SIZE")
        t = self.cycle
        if self.isr_on and self.sim.irq():
            self.service()
        if not st0["busy"] and not st1["busy"] and fs0 == fs1 and fs0["width"] and fs0["height"]:
            self.pos_obs.append((t, pos["x"], pos["y"], "idle", fs0["width"], fs0["height"]))
        self._check_si(si, pos, n_ev)
        self.last_poll = self.cycle

    def _check_si(self, si, pos, n_ev):
        """A start_at_init just answered, with nothing else moving the
        position since it was sent: POSITION is an INIT_POS written."""
        for c in si:
            movers = [e for e in self.events if e[0] >= c.t and e[1] in ("frame_done",
                                                                        "pos_clamped")]
            resets = [r for r in self.resets if r["t"] >= c.t]
            soft = [t for t, v in self.box_ok if t > c.t and v == 0]
            if movers or resets or soft:
                continue
            inits = self._values(self.timeline["INIT_POS"], c.t, self.cycle)
            want = {(regs.unpack("INIT_POS", w)["x"], regs.unpack("INIT_POS", w)["y"])
                    for w in inits}
            if (pos["x"], pos["y"]) not in want:
                self.fail("lost", f"start_at_init sent at clock {c.t} answered (busy low) but "
                                  f"POSITION is ({pos['x']}, {pos['y']}), not INIT_POS "
                                  f"{sorted(want)}")

    @staticmethod
    def _values(tl, lo, hi):
        """Values of a timeline in effect at some clock of ``[lo, hi]``."""
        out = [v for t, v in tl if t <= lo][-1:]
        return out + [v for t, v in tl if lo < t <= hi]

    # -- ops ----------------------------------------------------------------------------------
    def execute(self, op):
        self.counts["ops"] += 1
        if isinstance(op, P.Write):
            self.write(op.reg, op.word, op.strb)
        elif isinstance(op, P.Read):
            t = self.cycle
            self.reads.append((t, op.reg, self.read(op.reg)))
        elif isinstance(op, P.Raw):
            self._raw(op)
        elif isinstance(op, P.Bram):
            self._bram(op)
        elif isinstance(op, P.AReset):
            self.hard_reset(op.clocks)
        elif isinstance(op, P.Sink):
            self.sink_p = op.p
            self.set_sink(op.p)
        elif isinstance(op, P.Stall):
            self.sim.sink_ready(1e-12, 0)     # a share of 0: never ready
            self.advance(op.clocks)
            self.set_sink(self.sink_p)
        elif isinstance(op, P.Seq):
            seq = driver.recover() if op.name == "recover" else driver.start_tracking()
            self.run_seq(seq)
        else:
            raise TypeError(f"unknown op {op!r}")

    def _raw(self, op):
        if op.write:
            resp = self._wr(op.addr, op.word)
        else:
            _, resp = self._rd(op.addr)
        if resp != 2:
            self.fail("bus", f"{'write' if op.write else 'read'} of unmapped {op.addr:#x}: "
                             f"response {resp}, not SLVERR")

    def hard_reset(self, clocks):
        """``aresetn`` low for ``clocks`` clocks; the observer sets IRQ_ENABLE again."""
        c0 = self.sim.counters()
        t = self.cycle
        self.sim.set_reset(0)
        self.sim.step(clocks)
        self.sim.set_reset(1)
        c1 = self.sim.counters()
        # a beat the sink stalled is dropped with the reset: the stream
        # checker sees TVALID fall without a handshake, which AXI4-Stream
        # allows in reset (IHI0051 2.8.2); count those apart
        self.sim.step(2)
        self.stream_errors_at_reset += self.sim.counters()["stream_errors"] - c0["stream_errors"]
        self.resets.append(dict(t=t, t_end=self.cycle, in_a=c0["beats_in"],
                                out_a=c0["beats_out"], in_b=c1["beats_in"],
                                out_b=c1["beats_out"]))
        self.ledger.hard_reset(t)
        self.irq_seen.clear()
        self.flags_seen.clear()
        for n, w in self.reset_words.items():
            self.timeline[n].append((t, w))
        self.box_ok.append((t, 1))
        self.positions.append((t, 0, 0))
        self.enable_irq()

    def enable_irq(self):
        self.write("IRQ_ENABLE", regs.pack("IRQ_ENABLE", {c: 1 for c in _CAUSES}))

    # -- BRAM ---------------------------------------------------------------------------------
    def _bram(self, op):
        if not op.words:
            words = self.sim.bram_read(op.port, list(op.addrs))
            self.bram_reads.append((self.cycle, op.port, op.addrs, [int(w) for w in words]))
            for a, w in zip(op.addrs, words):
                if self._reads_zero(op.port, a) and w:
                    self.fail("bram", f"{op.port} word at {a:#x} reads {int(w):#x}, not 0")
            return
        refused_due = None
        for a, w, s in zip(op.addrs, op.words, op.strbs or (0xF,) * len(op.addrs)):
            due = self._bram_word(op.port, a, w, s)
            refused_due = refused_due or due
        if refused_due is not None:
            self.advance(32)
            if not [e for e in self.events if e[1] == "ps_write_refused" and e[0] >= refused_due]:
                self.fail("bram", f"a coef write at clock {refused_due} while STATUS.busy "
                                  f"was not flagged FLAGS.ps_write_refused")

    def _reads_zero(self, port, a):
        p = self.params
        if port == "patch":
            return a > self.patch_end
        k, part = a // layout.ENTRY_BYTES, (a // 8) % 8
        return k >= p.n_coef or part in (3, 6, 7)

    def _writable(self, port, a):
        k, part = a // layout.ENTRY_BYTES, (a // 8) % 8
        return port == "coef" and k < self.params.n_coef and part in layout.WRITABLE_PARTS

    def _bram_word(self, port, a, w, s):
        """One PS BRAM write, checked; returns its clock if it had to be refused."""
        n_ev = len(self.events)
        st0 = self.read("STATUS")
        self.advance(_SYNC_CLOCKS)
        before = self.sim.read32(port, a)
        t = self.cycle
        self.sim.write32(port, a, w, s)
        # no byte enabled is no write: nothing to refuse
        writable = self._writable(port, a) and s != 0
        if writable:
            self.last_coef_write = t
        after = self.sim.read32(port, a)
        st1 = self.read("STATUS")
        if self.isr_on and self.sim.irq():
            self.service()
        # a completion in between means busy fell and rose again
        moved = any(e[1] in _DONE for e in self.events[n_ev:])
        if moved or st0["busy"] != st1["busy"]:
            return None
        self.counts["bram_checked"] += 1
        m = _strobe_mask(s)
        merged = (before & ~m) | (w & m)
        if not st0["busy"]:
            want = merged if writable else before
            if after != want:
                self.fail("bram", f"{port} write of {w:#x} (strb {s:#x}) at {a:#x} while idle: "
                                  f"reads {after:#x}, not {want:#x}")
            return None
        if writable and merged != before and after == merged:
            self.fail("bram", f"coef write at {a:#x} while busy reached the memory")
        return t if writable else None

    # -- driver sequences -------------------------------------------------------------------------
    def run_seq(self, seq):
        """Carry out a :mod:`sw_ps.driver` sequence through the observer."""
        value = None
        try:
            while True:
                op = seq.send(value)
                value = self._seq_op(op)
        except StopIteration as stop:
            return stop.value

    def _seq_op(self, op):
        if isinstance(op, RegRead):
            return self.read(op.name)
        if isinstance(op, RegWrite):
            self.write(op.name, op.word)
            return None
        if isinstance(op, BramRead):
            return self.sim.read32(op.port, op.addr)
        if isinstance(op, BramWrite):
            if self._writable(op.port, op.addr):
                self.last_coef_write = self.cycle
            self.sim.write32(op.port, op.addr, op.word, op.strb)
            return None
        if isinstance(op, WaitIrq):
            return self._wait_irq(op)
        raise TypeError(f"a driver sequence yielded {op!r}")

    def _wait_irq(self, op):
        """Clock until the interrupt, feeding ``clean_feed`` frames meanwhile."""
        c = self.prog.clean
        limit = T_BUSY + op.frames * P.frame_clocks(P.FrameSpec(c.w, c.h, _H_IDLE, _V_IDLE))
        end = self.cycle + limit
        while self.cycle < end:
            if self.sim.irq():
                return None
            # only a patch capture needs a frame; the others come without video
            if (self.clean_feed is not None and op.cause == "patch_done"
                    and self.sim.counters()["source_queued"] == 0):
                self.push_frame(*self.clean_feed)
            self.sim.run(min(POLL, end - self.cycle), irq=True)
            if not self.sim.irq() and self.cycle - self.last_poll >= POLL:
                self.poll()
        raise DriverError(f"no interrupt within {limit} clocks ({op.cause} expected)")

    # -- phases ---------------------------------------------------------------------------
    def start(self):
        self.sim.reset()
        self.set_sink(self.sink_p)
        self.enable_irq()

    def run_ops(self):
        """The ops at their times, then the rest of the program's video."""
        for op in self.prog.ops:
            self.advance(op.wait)
            self.execute(op)
        while self.frames or self.sim.counters()["source_queued"]:
            self.advance(POLL)

    def drain(self):
        """Clean video and no new command until every command sent so far is
        answered, or :func:`drain_bound` clocks: what is left is a hang."""
        self.auto_feed = "drain"
        self.frames = []
        self.set_sink(self.sink_p)
        t0 = self.t_drain = self.cycle
        self.ledger.arm_track(t0)
        bound = drain_bound(self.prog.clean.w, self.prog.clean.h)
        while self.ledger.pending(before=t0 + 1) and self.cycle < t0 + bound:
            self.advance(POLL)
        for c in self.ledger.close(self.cycle, before=t0):
            self.fail("hang", f"{c.kind} sent at clock {c.t} unanswered after the drain "
                              f"({self.cycle - t0} clocks of clean {self.prog.clean.w}x"
                              f"{self.prog.clean.h} video)")
        self.auto_feed = None

    def wait_video(self, limit=None):
        """Clock until every queued beat has been taken and has left."""
        self.set_sink(1.0)
        limit = limit or 4 * max(0, self.n_pushed - self.sim.counters()["beats_in"]) + 400_000
        end = self.cycle + limit
        while self.cycle < end:
            c = self.sim.counters()
            want = len(delivery(c["beats_in"], self.resets)[0])
            if c["source_queued"] == 0 and c["beats_out"] >= want:
                break
            self.advance(min(POLL, end - self.cycle))
        else:
            c = self.sim.counters()
            raise Hang(f"video stalled: {self.n_pushed - c['beats_in']} beats never taken, "
                       f"{c['beats_in'] - c['beats_out']} in the design")
        self.advance(16)
        self.set_sink(self.sink_p)

    def inputs(self):
        """``(data, flags)`` of the beats the design accepted."""
        n = self.sim.counters()["beats_in"]
        data = np.concatenate(self.in_data) if self.in_data else np.zeros((0, 12), np.uint8)
        flags = np.concatenate(self.in_flags) if self.in_flags else np.zeros(0, np.uint8)
        return data[:n], flags[:n]

    def outputs(self):
        self.take_output()
        return np.concatenate(self.out_data), np.concatenate(self.out_flags)

    def close(self):
        self.sim.close()
