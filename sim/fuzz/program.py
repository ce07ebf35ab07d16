# SPDX-License-Identifier: BSD-2-Clause
"""Fuzz programs: what the PS does, when, and the video it does it against.

A :class:`Program` is a list of frames (:class:`FrameSpec`, some with broken
framing, sizes changing between runs of frames) streamed from clock 0, a
list of ops, each after ``wait`` clocks (counted from the end of the op
before it), and the clean initialisation that ends it (:class:`CleanSpec`).
:func:`generate` draws one from a seed with a numpy ``Generator``: the same
seed always gives the same program, so a failing program is replayed with
``python -m sim.fuzz --seed N --programs 1``.

Ops (``describe()`` is the one-line form printed on failure):

=========  ================================================================
``Write``  AXI4-Lite write of a register word (any register; strobes)
``Read``   AXI4-Lite read of a register
``Raw``    read or write of an address outside the map (SLVERR expected)
``Bram``   writes (then reads back) or reads on the ``patch``/``coef`` port
``AReset`` ``aresetn`` low for ``clocks`` clocks
``Sink``   the output's ready: a random share ``p`` of the clocks
``Stall``  the output's ready low for ``clocks`` clocks
``Seq``    a wait-free driver sequence (``recover``, ``start_tracking``)
=========  ================================================================

``IRQ_ENABLE`` is the observer's (the runner's interrupt handler keeps every
cause enabled), so no op writes it.
"""

from dataclasses import asdict, dataclass

import numpy as np

from rtl.spec import layout, timing
from rtl.spec.params import BUILD_MAX_HEIGHT, BUILD_MAX_WIDTH, FixedParams
from sw_ps import regs

__all__ = ["Write", "Read", "Raw", "Bram", "AReset", "Sink", "Stall", "Seq", "FrameSpec",
           "CleanSpec", "Program", "generate", "DEFECTS", "command_word", "frame_clocks"]

PPC = timing.PIXELS_PER_CLOCK
#: Broken framings a frame may have (``sim.fuzz.video.frame_beats`` applies them).
DEFECTS = ("short_line", "long_line", "no_tlast", "extra_tlast", "no_tuser", "extra_tuser",
           "truncate", "extra_lines")
#: Registers a random ``Write`` may hit (``IRQ_ENABLE`` is the observer's).
_WRITABLE = ("CONTROL", "COMMAND", "INIT_POS", "BOX_SIZE", "BOX_COLOUR", "GREY_WEIGHTS",
             "PSR_THRESHOLD", "FLAGS", "IRQ_STATUS")
_READ_ONLY = ("ID", "CONFIG", "STATUS", "POSITION", "FRAME_COUNT", "PEAK", "PSR", "CYCLES",
              "FRAME_SIZE", "ERR_TLAST", "ERR_SOF")


# -- ops ------------------------------------------------------------------------------


@dataclass(frozen=True)
class Write:
    """AXI4-Lite write of ``word`` (byte strobes ``strb``) to register ``reg``."""
    wait: int
    reg: str
    word: int
    strb: int = 0xF

    def describe(self):
        fields = regs.unpack(self.reg, self.word) if self.reg in regs.FIELDS else {}
        shown = ",".join(f"{k}={v}" for k, v in fields.items() if v)
        s = "" if self.strb == 0xF else f" strb={self.strb:#x}"
        return f"+{self.wait} W {self.reg}={self.word:#010x} ({shown}){s}"


@dataclass(frozen=True)
class Read:
    """AXI4-Lite read of register ``reg``."""
    wait: int
    reg: str

    def describe(self):
        return f"+{self.wait} R {self.reg}"


@dataclass(frozen=True)
class Raw:
    """Access at byte address ``addr`` outside the register map."""
    wait: int
    addr: int
    write: bool
    word: int = 0

    def describe(self):
        return f"+{self.wait} {'W' if self.write else 'R'} @{self.addr:#05x}" + (
            f"={self.word:#010x}" if self.write else "")


@dataclass(frozen=True)
class Bram:
    """Words at byte addresses ``addrs`` of BRAM ``port``: written (with
    ``strbs``) when ``words`` is given, else read."""
    wait: int
    port: str
    addrs: tuple
    words: tuple = ()
    strbs: tuple = ()

    def describe(self):
        what = "write" if self.words else "read"
        return (f"+{self.wait} BRAM {self.port} {what} {len(self.addrs)} words at "
                f"{', '.join(f'{a:#x}' for a in self.addrs[:4])}"
                + (" ..." if len(self.addrs) > 4 else ""))


@dataclass(frozen=True)
class AReset:
    """``aresetn`` low for ``clocks`` clocks."""
    wait: int
    clocks: int

    def describe(self):
        return f"+{self.wait} aresetn low {self.clocks} clocks"


@dataclass(frozen=True)
class Sink:
    """The output's ``tready`` high on a seeded share ``p`` of the clocks."""
    wait: int
    p: float
    seed: int = 0

    def describe(self):
        return f"+{self.wait} sink ready p={self.p:.3f}"


@dataclass(frozen=True)
class Stall:
    """The output's ``tready`` low for ``clocks`` clocks, then as before."""
    wait: int
    clocks: int

    def describe(self):
        return f"+{self.wait} sink stall {self.clocks} clocks"


@dataclass(frozen=True)
class Seq:
    """A driver sequence without waits: ``recover`` or ``start_tracking``."""
    wait: int
    name: str

    def describe(self):
        return f"+{self.wait} driver.{self.name}()"


def op_dict(op):
    """JSON form of an op."""
    return {"op": type(op).__name__, **asdict(op)}


# -- the video --------------------------------------------------------------------------


@dataclass(frozen=True)
class FrameSpec:
    """One input frame: ``w x h`` pixels of seeded random content, ``hidle``
    idle clocks before every line, ``vidle`` more before the frame, and an
    optional broken framing ``defect`` (one of :data:`DEFECTS`) with its
    integer arguments ``darg``."""
    w: int
    h: int
    hidle: int = 0
    vidle: int = 0
    defect: str = None
    darg: tuple = ()
    seed: int = 0

    def describe(self):
        d = f" {self.defect}{list(self.darg)}" if self.defect else ""
        return f"{self.w}x{self.h} hidle={self.hidle} vidle={self.vidle}{d}"


def frame_clocks(spec):
    """Nominal clocks of a frame (no back-pressure)."""
    return spec.vidle + spec.h * (spec.w // PPC + spec.hidle)


@dataclass(frozen=True)
class CleanSpec:
    """The clean re-initialisation: ``frames`` tracked frames (after the
    initialisation frame) of ``w x h``, the target box ``(x, y, bw, bh)``
    in the first, ``seed`` for the scene and the PS's InitConfig."""
    w: int
    h: int
    box: tuple
    frames: int = 2
    seed: int = 0


@dataclass
class Program:
    """A fuzz program (see the module docstring)."""
    seed: int
    frames: list
    ops: list
    clean: CleanSpec
    sink_p: float = 1.0
    name: str = ""

    def describe(self):
        """The whole program, one line an item (printed on failure)."""
        lines = [f"program {self.name or self.seed}: seed {self.seed}, sink p={self.sink_p:.3f}, "
                 f"clean {self.clean.w}x{self.clean.h} box {self.clean.box}"]
        lines += [f"  frame {k}: {f.describe()}" for k, f in enumerate(self.frames)]
        lines += [f"  op {k}: {op.describe()}" for k, op in enumerate(self.ops)]
        return "\n".join(lines)

    def as_dict(self):
        return dict(seed=self.seed, name=self.name, sink_p=self.sink_p,
                    frames=[asdict(f) for f in self.frames], ops=[op_dict(o) for o in self.ops],
                    clean=asdict(self.clean))


def command_word(**bits):
    """The COMMAND word with the named strobe bits."""
    return regs.pack("COMMAND", bits)


# -- the generator -------------------------------------------------------------------------

#: Sizes at the design's edges: 1-beat lines, 1-line frames, the widest and
#: tallest frames the build accepts and one beyond each.
_EDGE_SIZES = ((4, 1), (4, 2), (8, 1), (4, 3), (12, 5), (BUILD_MAX_WIDTH, 2),
               (BUILD_MAX_WIDTH + 4, 2), (4, BUILD_MAX_HEIGHT), (4, BUILD_MAX_HEIGHT + 3),
               (1024, 1))


def _size(rng):
    """A random frame size: mostly small, some tiny, a few at the edges."""
    u = rng.random()
    if u < 0.75:
        return int(PPC * rng.integers(16, 161)), int(rng.integers(32, 401))
    if u < 0.92:
        return int(PPC * rng.integers(1, 16)), int(rng.integers(1, 32))
    return _EDGE_SIZES[int(rng.integers(len(_EDGE_SIZES)))]


def _defect(rng, w, h):
    """A broken framing for a ``w x h`` frame, as ``(name, darg)``."""
    name = DEFECTS[int(rng.integers(len(DEFECTS)))]
    per_line = w // PPC
    line = int(rng.integers(0, h))
    beat = int(rng.integers(0, per_line))
    n = int(rng.integers(1, 9))
    return name, (line, beat, n)


def _frame(rng, w, h, seed, defect_p):
    u = rng.random()
    hidle = 0 if u < 0.4 else int(rng.integers(1, 9)) if u < 0.7 else max(4, w // 40)
    u = rng.random()
    vidle = (int(rng.integers(0, 65)) if u < 0.3 else int(rng.integers(64, 4001)) if u < 0.8
             else int(rng.integers(20_000, 300_001)))
    d, darg = (_defect(rng, w, h) if rng.random() < defect_p else (None, ()))
    return FrameSpec(w, h, hidle, vidle, d, darg, seed)


def _frames(rng, seed, big, budget):
    """Runs of frames of one to three sizes, within ``budget`` nominal clocks."""
    sizes = [(1280, 720)] if big else [_size(rng) for _ in range(int(rng.integers(1, 4)))]
    frames, total, k = [], 0, 0
    n = int(rng.integers(4, 13))
    while len(frames) < n:
        w, h = sizes[int(rng.integers(len(sizes)))]
        for _ in range(int(rng.integers(1, 5))):
            f = _frame(rng, w, h, seed * 1000 + k, 0.15)
            k += 1
            if frames and total + frame_clocks(f) > budget:
                return frames
            frames.append(f)
            total += frame_clocks(f)
    return frames


def _in_frame(rng, w, h):
    return int(rng.integers(0, w)), int(rng.integers(0, h))


def _init_pos(rng, sizes):
    w, h = sizes[int(rng.integers(len(sizes)))]
    u = rng.random()
    if u < 0.7:
        x, y = _in_frame(rng, w, h)
    elif u < 0.85:
        x, y = int(rng.integers(0, 1 << 13)), int(rng.integers(0, 1 << 12))
    else:
        x = (w + int(rng.integers(0, 64))) % (1 << 13)      # just beyond the frame
        y = (h + int(rng.integers(0, 64))) % (1 << 12)
    return regs.pack("INIT_POS", dict(x=x, y=y))


def _command(rng):
    u = rng.random()
    if u < 0.9:
        bits = [("capture_patch", 0.34), ("h_from_ps", 0.24), ("start_at_init", 0.32),
                ("soft_reset", 0.10)]
        names, ps = zip(*bits)
        b = {names[int(rng.choice(len(names), p=ps))]: 1}
    else:
        b = {n: int(rng.random() < 0.5) for n in regs.FIELDS["COMMAND"]}
        b = b if any(b.values()) else {"start_at_init": 1, "capture_patch": 1}
    return command_word(**b)


def _random_word(rng, reg, sizes):
    """A random value for a writable register."""
    if reg == "COMMAND":
        return _command(rng)
    if reg == "INIT_POS":
        return _init_pos(rng, sizes)
    if reg == "CONTROL":
        # tracking mostly on, without update half the time (a pass is
        # then about 60 k clocks, not 225 k): more passes end in a program
        return regs.pack("CONTROL", dict(operate=int(rng.random() < 0.85),
                                         track=int(rng.random() < 0.7),
                                         update=int(rng.random() < 0.4),
                                         box_en=int(rng.random() < 0.7)))
    if reg == "BOX_SIZE":
        wh = [int(rng.integers(0, 4096)) if rng.random() < 0.1 else int(rng.integers(4, 129))
              for _ in range(2)]
        return regs.pack("BOX_SIZE", dict(w=wh[0], h=wh[1], thickness=int(rng.integers(0, 4))))
    if reg == "PSR_THRESHOLD":
        return 0 if rng.random() < 0.6 else int(rng.integers(0, 1 << 20))
    if reg in ("FLAGS", "IRQ_STATUS"):
        return int(rng.integers(0, 1 << 11))
    return int(rng.integers(0, 1 << 24))           # GREY_WEIGHTS, BOX_COLOUR


def _coef_addrs(rng, p, n):
    """Byte addresses of ``n`` coefficient words: mostly A and B, some Hc,
    some beyond the entries (inside the aperture)."""
    out = []
    for _ in range(n):
        u = rng.random()
        part = (int(rng.choice(layout.WRITABLE_PARTS)) if u < 0.75
                else int(rng.choice([3, 4, 5, 6, 7])))
        k = int(rng.integers(0, p.n_coef)) if rng.random() < 0.95 else \
            int(rng.integers(p.n_coef, layout.coef_aperture(p) // layout.ENTRY_BYTES))
        out.append(layout.ENTRY_BYTES * k + 8 * part + 4 * int(rng.integers(0, 2)))
    return tuple(out)


def _bram(rng, wait, p):
    port = "coef" if rng.random() < 0.8 else "patch"
    n = int(rng.integers(1, 33))
    if port == "coef":
        addrs = _coef_addrs(rng, p, n)
    else:
        addrs = tuple(int(a) for a in 4 * rng.integers(0, layout.patch_aperture(p) // 4, n))
    if rng.random() < 0.25:
        return Bram(wait, port, addrs)
    words = tuple(int(w) for w in rng.integers(0, 1 << 32, n, dtype=np.uint64))
    strbs = tuple(0xF if rng.random() < 0.8 else int(rng.integers(0, 16)) for _ in range(n))
    return Bram(wait, port, addrs, words, strbs)


#: (weight, kind) of the random ops.
_KINDS = ((25, "command"), (12, "control"), (9, "init_pos"), (6, "box"), (4, "misc_rw"),
          (3, "w1c"), (2, "ro"), (5, "read"), (2, "raw"), (10, "bram"), (2, "areset"),
          (3, "sink"), (5, "stall"), (2, "recover"), (4, "start"))


def _op(rng, kind, wait, sizes, p, seed):
    if kind == "command":
        return Write(wait, "COMMAND", _command(rng))
    if kind in ("control", "init_pos"):
        reg = "CONTROL" if kind == "control" else "INIT_POS"
        return Write(wait, reg, _random_word(rng, reg, sizes))
    if kind == "box":
        reg = "BOX_SIZE" if rng.random() < 0.6 else "BOX_COLOUR"
        return Write(wait, reg, _random_word(rng, reg, sizes))
    if kind == "misc_rw":
        reg = "GREY_WEIGHTS" if rng.random() < 0.5 else "PSR_THRESHOLD"
        strb = 0xF if rng.random() < 0.7 else int(rng.integers(0, 16))
        return Write(wait, reg, _random_word(rng, reg, sizes), strb)
    if kind == "w1c":
        reg = "FLAGS" if rng.random() < 0.5 else "IRQ_STATUS"
        return Write(wait, reg, _random_word(rng, reg, sizes))
    if kind == "ro":
        return Write(wait, _READ_ONLY[int(rng.integers(len(_READ_ONLY)))],
                     int(rng.integers(0, 1 << 32, dtype=np.uint64)))
    if kind == "read":
        names = list(regs.ACCESS)
        return Read(wait, names[int(rng.integers(len(names)))])
    if kind == "raw":
        mapped = set(regs.offset(n) for n in regs.ACCESS)
        addr = int(rng.choice([a for a in range(0, 0x1000, 4) if a not in mapped][:64] + [0xFFC]))
        return Raw(wait, addr, bool(rng.random() < 0.5),
                   int(rng.integers(0, 1 << 32, dtype=np.uint64)))
    if kind == "bram":
        return _bram(rng, wait, p)
    if kind == "areset":
        return AReset(wait, int(rng.integers(1, 21)))
    if kind == "sink":
        return Sink(wait, float(rng.choice([1.0, rng.uniform(0.3, 1.0)])), seed)
    if kind == "stall":
        return Stall(wait, int(rng.integers(1, 20_001)))
    return Seq(wait, "recover" if kind == "recover" else "start_tracking")


def _setup(rng, frames):
    """A head start for half the programs: what the driver's initialise()
    and start_tracking() write, without their waits, so that tracking runs
    while the rest of the program interferes."""
    w, h = frames[0].w, frames[0].h
    x, y = _in_frame(rng, w, h)
    ops = [Write(int(rng.integers(0, 50)), "INIT_POS", regs.pack("INIT_POS", dict(x=x, y=y))),
           Write(0, "BOX_SIZE", regs.pack("BOX_SIZE", dict(w=int(rng.integers(8, 65)),
                                                           h=int(rng.integers(8, 65)),
                                                           thickness=1))),
           Write(0, "COMMAND", command_word(start_at_init=1, capture_patch=1))]
    if rng.random() < 0.8:
        ops.append(Write(int(rng.integers(0, 5000)), "CONTROL",
                         regs.pack("CONTROL", dict(operate=1, track=1,
                                                   update=int(rng.random() < 0.5), box_en=1))))
    return ops


def _times(rng, frames, n):
    """``n`` op times over the video: some uniform, some near a frame's
    start, some right after the op before (races between commands)."""
    starts = np.cumsum([0] + [frame_clocks(f) for f in frames])
    total = int(starts[-1])
    t = []
    for _ in range(n):
        u = rng.random()
        if t and u < 0.3:
            t.append(t[-1] + int(rng.integers(0, 201)))
        elif u < 0.65:
            t.append(int(rng.integers(0, max(1, total))))
        else:
            k = int(rng.integers(len(frames)))
            s = int(starts[k]) + frames[k].vidle         # frame k's first beat
            t.append(max(0, s + int(rng.integers(-300, 301))))
    return sorted(t)


def _clean(rng, seed, frames, big):
    """The clean re-initialisation: the last size if it suits tracking, else a new one."""
    w, h = frames[-1].w, frames[-1].h
    if big:
        w, h = 1280, 720
    elif not (64 <= w <= 640 and 48 <= h <= 400) or rng.random() < 0.3:
        w, h = int(PPC * rng.integers(16, 81)), int(rng.integers(48, 241))
    bw, bh = int(rng.integers(16, 49)), int(rng.integers(16, 49))
    x = int(rng.integers(0, max(1, w - bw)))
    y = int(rng.integers(0, max(1, h - bh)))
    return CleanSpec(w, h, (x, y, bw, bh), frames=2, seed=seed)


def generate(seed, *, big=False, budget=1_200_000, params=None):
    """The random program of ``seed``.

    Parameters
    ----------
    seed : int
        Seeds the numpy Generator that draws everything.
    big : bool
        1280x720 frames throughout (the long run has a few).
    budget : int
        Nominal clocks of the random part's video.
    params : FixedParams
        The design's parameters (coefficient layout).

    Returns
    -------
    Program
    """
    p = params or FixedParams()
    rng = np.random.default_rng(seed)
    frames = _frames(rng, seed, big, budget)
    sizes = sorted({(f.w, f.h) for f in frames})
    ops = _setup(rng, frames) if rng.random() < 0.6 else []
    kinds, weights = zip(*((k, w) for w, k in _KINDS))
    weights = np.array(weights, float) / sum(weights)
    n = int(rng.integers(8, 41))
    prev = sum(o.wait for o in ops)
    for t in _times(rng, frames, n):
        kind = kinds[int(rng.choice(len(kinds), p=weights))]
        ops.append(_op(rng, kind, max(0, t - prev), sizes, p, seed))
        prev = max(prev, t)
    sink_p = 1.0 if rng.random() < 0.5 else float(rng.uniform(0.5, 1.0))
    return Program(seed, frames, ops, _clean(rng, seed, frames, big), sink_p, name=str(seed))
