# SPDX-License-Identifier: BSD-2-Clause
"""The C++ Verilator harness of the whole design: its build and its ctypes API.

``sim/cosim/cxx/harness.cpp`` wraps the Verilated ``mosse_tracker`` itself
(no HDL bench, no ``--timing``) with a clock, an AXI4-Stream video source and
sink, an AXI4-Lite master and the two BRAM ports, advanced in one C++ loop:
Python runs only between calls. :func:`build_library` builds it, once per
content of the emitted Verilog, the harness and the flags, into
``build/cxx/<hash>/``; :class:`CxxSim` is the low-level API over the loaded
library. The PS driver runs on it through :class:`sim.cosim.cxx_run.CxxRunner`.

Byte order: source beats are 12 bytes, most significant first
(:func:`sim.video_io.frame_to_tb_bytes`); the sink's beats are 12 bytes,
least significant first, as the HDL bench's sink writes them
(:func:`sim.video_io.tb_bytes_to_frame`).
"""

import ctypes
import fcntl
import hashlib
import importlib.metadata
import pathlib
import re
import shutil
import subprocess
import sys
from collections import deque

import numpy as np

from rtl.spec import timing
from sim.video_io import frame_to_tb_bytes, tb_bytes_to_frame
from sw_ps.ops import PORTS

__all__ = ["CxxSim", "build_library", "load_library", "raster_beats", "check_sequence",
           "VERILATOR_FLAGS", "OPT_FAST", "CXXFLAGS", "PGO_USE", "BUILD", "SOURCES", "emitted_top"]

ROOT = pathlib.Path(__file__).resolve().parents[2]
SRC = pathlib.Path(__file__).resolve().parent / "cxx"
#: The harness's own sources (part of the build's hash).
SOURCES = (SRC / "harness.cpp", SRC / "harness.h")
BUILD = ROOT / "build" / "cxx"
LIB_NAME = "libmosse4k_cxx.so"
ABI_VERSION = 1

#: Verilator's flags (the reason for each is in docs/simulation.md).
VERILATOR_FLAGS = ("--cc", "--exe", "-O3", "--x-assign", "fast", "--x-initial", "fast",
                   "--noassert", "-Wno-fatal")
#: gcc's optimisation of the model's per-clock code and of the runtime (make's
#: OPT_FAST and OPT_GLOBAL): -O3 measured faster than -O2 here.
OPT_FAST = "-O3"
#: More gcc flags: calls inside the shared library bind directly (no PLT, no
#: interposition), measured a few per cent faster; -march=native was not.
CXXFLAGS = ("-fno-semantic-interposition", "-fno-plt")
#: gcc's flags of the profile-guided build (after the training run): the
#: profile's branch and call frequencies; code the training did not run is
#: optimised as without a profile, not for size.
PGO_USE = ("-fprofile-use", "-fprofile-partial-training", "-Wno-missing-profile")

# error codes of harness.h
TIMEOUT, EHANDLE, EARG, EPORT, EADDR = -1, -10, -11, -12, -13
STOP_IRQ, STOP_FRAMES_OUT, STOP_SOURCE_LOW = 1, 2, 4
BEAT = 12

_u8p = np.ctypeslib.ndpointer(np.uint8, flags="C_CONTIGUOUS")
_u32p = np.ctypeslib.ndpointer(np.uint32, flags="C_CONTIGUOUS")
_u64p = np.ctypeslib.ndpointer(np.uint64, flags="C_CONTIGUOUS")
_H = ctypes.c_void_p
_SIGNATURES = {
    "mh_abi_version": (ctypes.c_int, []),
    "mh_create": (_H, []),
    "mh_free": (None, [_H]),
    "mh_counter_count": (ctypes.c_int, []),
    "mh_counter_name": (ctypes.c_char_p, [ctypes.c_int]),
    "mh_counters": (ctypes.c_int, [_H, _u64p, ctypes.c_int]),
    "mh_set_reset": (ctypes.c_int, [_H, ctypes.c_int]),
    "mh_irq": (ctypes.c_int, [_H]),
    "mh_step": (ctypes.c_int64, [_H, ctypes.c_uint64]),
    "mh_run_until_irq": (ctypes.c_int64, [_H, ctypes.c_uint64]),
    "mh_run": (ctypes.c_int64, [_H, ctypes.c_uint64, ctypes.c_uint32, ctypes.c_uint64]),
    "mh_source_push": (ctypes.c_int, [_H, _u8p, _u8p, _u32p, ctypes.c_uint64]),
    "mh_sof_cycles": (ctypes.c_int64, [_H, _u64p, ctypes.c_uint64]),
    "mh_sink_config": (ctypes.c_int, [_H, ctypes.c_uint32, ctypes.c_uint32]),
    "mh_sink_ready": (ctypes.c_int, [_H, ctypes.c_double, ctypes.c_uint64]),
    "mh_sink_record": (ctypes.c_int, [_H, ctypes.c_int]),
    "mh_sink_available": (ctypes.c_int64, [_H]),
    "mh_sink_take": (ctypes.c_int64, [_H, _u8p, _u8p, ctypes.c_uint64]),
    "mh_axil_write": (ctypes.c_int, [_H, ctypes.c_uint32, ctypes.c_uint32, ctypes.c_uint32,
                                     ctypes.c_uint64]),
    "mh_axil_read": (ctypes.c_int, [_H, ctypes.c_uint32, ctypes.POINTER(ctypes.c_uint32),
                                    ctypes.c_uint64]),
    "mh_bram_aperture": (ctypes.c_int64, [_H, ctypes.c_int]),
    "mh_bram_write": (ctypes.c_int, [_H, ctypes.c_int, _u32p, _u32p, _u8p, ctypes.c_uint64]),
    "mh_bram_read": (ctypes.c_int, [_H, ctypes.c_int, _u32p, _u32p, ctypes.c_uint64]),
    "mh_bram_write1": (ctypes.c_int, [_H, ctypes.c_int, ctypes.c_uint32, ctypes.c_uint32,
                                      ctypes.c_uint32]),
    "mh_bram_read1": (ctypes.c_int64, [_H, ctypes.c_int, ctypes.c_uint32]),
    "mh_check_sequence": (ctypes.c_int, [_u8p, _u8p, _u8p, _u8p, ctypes.c_uint64,
                                         ctypes.c_uint32, ctypes.c_uint32, _u64p]),
}


# -- the build -------------------------------------------------------------------------


def _port_bits(verilog, name):
    """Width of input ``name`` of the emitted module (``input [N:0] name;``)."""
    m = re.search(rf"^\s*input \[(\d+):0\] {re.escape(name)};", verilog, re.M)
    if not m:
        raise RuntimeError(f"the emitted Verilog has no input {name}")
    return int(m.group(1)) + 1


def _verilator_version():
    try:
        return importlib.metadata.version("verilator")
    except importlib.metadata.PackageNotFoundError:
        return "unknown"


def _build_spec(text, opt_fast, cxxflags, threads, pgo):
    """Everything that decides the library: the hash covers all of it."""
    from rtl.flow.build import WAIVERS
    defines = {"MH_PATCH_ABITS": _port_bits(text, "bram_patch_addr"),
               "MH_COEF_ABITS": _port_bits(text, "bram_coef_addr"),
               "MH_CTRL_ABITS": _port_bits(text, "s_axi_ctrl_awaddr")}
    vflags = list(VERILATOR_FLAGS) + (["--threads", str(threads)] if threads else [])
    cflags = ["-fPIC", *cxxflags, *(f"-D{k}={v}" for k, v in sorted(defines.items()))]
    h = hashlib.sha256()
    for part in [text, *(s.read_text() for s in (*SOURCES, WAIVERS)), repr(vflags),
                 repr(cflags), opt_fast, f"pgo={bool(pgo)}", _verilator_version()]:
        h.update(part.encode())
        h.update(b"\0")
    return h.hexdigest()[:16], vflags, cflags


def _logged(cmd, log, quiet, env=None):
    """Run ``cmd`` with its output in ``log``; one line of RuntimeError if it fails."""
    log.write(" ".join(cmd) + "\n")
    log.flush()
    if not quiet:
        print(f"cxx harness: {' '.join(cmd[:3])} ... (log in {log.name})", flush=True)
    r = subprocess.run(cmd, env=env, cwd=ROOT, stdout=log, stderr=subprocess.STDOUT)
    if r.returncode != 0:
        raise RuntimeError(f"building the C++ harness failed ({cmd[0]} exit {r.returncode}); "
                           f"see {log.name}")


def _compile(obj, verilog, vflags, cflags, ldflags, opt_fast, jobs, log, quiet):
    """Verilate ``verilog`` with the harness into ``obj`` and link the library there."""
    from rtl.flow.build import WAIVERS
    from rtl.flow.tools import tool_env
    env = tool_env()
    _logged(["verilator", *vflags, "--top-module", "mosse_tracker", "--prefix", "Vmosse_tracker",
             "--Mdir", str(obj), "-o", LIB_NAME, "-CFLAGS", " ".join(cflags),
             "-LDFLAGS", " ".join(ldflags), str(WAIVERS), str(verilog),
             str(SRC / "harness.cpp")], log, quiet, env)
    _logged(["make", "-C", str(obj), "-f", "Vmosse_tracker.mk", f"-j{jobs}",
             f"OPT_FAST={opt_fast}", f"OPT_GLOBAL={opt_fast}", LIB_NAME], log, quiet, env)


def build_library(verilog, *, opt_fast=OPT_FAST, cxxflags=CXXFLAGS, threads=None, pgo=True,
                  jobs=1, quiet=True):
    """Build the harness and the Verilated ``verilog`` into one shared library.

    Parameters
    ----------
    verilog : str or path
        The text of the emitted ``mosse_tracker`` (:func:`emitted_top`), or
        the path of a file holding it.
    opt_fast : str
        gcc's optimisation level of the per-clock code (make's ``OPT_FAST``
        and ``OPT_GLOBAL``).
    cxxflags : sequence of str
        More gcc flags (default :data:`CXXFLAGS`).
    threads : int or None
        Verilator's ``--threads`` (None: single-threaded model).
    pgo : bool
        Profile-guided optimisation: build instrumented, run a short 720p
        system run on it (``python -m sim.cosim.cxx_run --train``), build
        again with the profile (:data:`PGO_USE`).
    jobs : int
        Parallel compiles of make.

    Returns
    -------
    pathlib.Path
        The library, ``build/cxx/<hash>/libmosse4k_cxx.so``; built only if
        missing (under a file lock, so concurrent callers build it once).
    """
    # read once: the build is of the text hashed
    text = verilog.read_text() if isinstance(verilog, pathlib.Path) else str(verilog)
    key, vflags, cflags = _build_spec(text, opt_fast, cxxflags, threads, pgo)
    out = BUILD / key
    lib = out / LIB_NAME
    if lib.exists():
        return lib
    BUILD.mkdir(parents=True, exist_ok=True)
    with open(BUILD / ".build.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if lib.exists():            # another process built it meanwhile
            return lib
        print(f"building the C++ harness into {out} (once per change of the design, the "
              f"harness or the flags) ...", flush=True)
        obj = out / "obj"
        shutil.rmtree(obj, ignore_errors=True)
        obj.mkdir(parents=True)
        v = out / "mosse_tracker.v"
        v.write_text(text)
        args = (opt_fast, jobs)
        with open(out / "build.log", "w") as log:
            if pgo:
                gen = ["-fprofile-generate"]
                _compile(obj, v, vflags, cflags + gen, ["-shared", *gen], *args, log, quiet)
                _logged([sys.executable, "-m", "sim.cosim.cxx_run", "--train",
                         str(obj / LIB_NAME)], log, quiet)
                for f in [*obj.glob("*.o"), *obj.glob("*.a"), *obj.glob("*.gch"),
                          obj / LIB_NAME]:
                    f.unlink()      # everything but the profile (*.gcda) is built again
                cflags = cflags + list(PGO_USE)
            _compile(obj, v, vflags, cflags, ["-shared"], *args, log, quiet)
        tmp = out / (LIB_NAME + ".tmp")
        shutil.copyfile(obj / LIB_NAME, tmp)
        tmp.rename(lib)
        shutil.rmtree(obj, ignore_errors=True)   # hundreds of MB of objects and headers
    return lib


_LOADED = {}
_TOP = {}


def emitted_top():
    """The current design's Verilog (``rtl.flow.build.emit_top``), emitted once
    per process (it takes seconds) into a file of this process's own, so
    that concurrent processes never read a file another one is writing."""
    if "v" not in _TOP:
        import os
        from rtl.flow.build import emit_top
        BUILD.mkdir(parents=True, exist_ok=True)
        path = emit_top(BUILD / f"mosse_tracker.{os.getpid()}.v")
        try:
            _TOP["v"] = path.read_text()
        finally:
            path.unlink()
    return _TOP["v"]


def load_library(path=None, **build_kw):
    """The loaded harness library (ctypes), built first if needed.

    ``path`` names a library already built; without it the current design
    is emitted and :func:`build_library` run with ``build_kw``.
    """
    if path is None:
        path = build_library(emitted_top(), **build_kw)
    path = str(path)
    if path not in _LOADED:
        lib = ctypes.CDLL(path)
        for name, (res, args) in _SIGNATURES.items():
            fn = getattr(lib, name)
            fn.restype, fn.argtypes = res, args
        if lib.mh_abi_version() != ABI_VERSION:
            raise RuntimeError(f"{path}: harness ABI {lib.mh_abi_version()}, this wrapper "
                               f"speaks {ABI_VERSION}")
        _LOADED[path] = lib
    return _LOADED[path]


# -- the video raster ---------------------------------------------------------------------


def raster_beats(frame):
    """``(data, flags, idle)`` of one frame with CTA-861 blanking.

    ``data`` is ``(n, 12)`` uint8 (most significant byte first), ``flags``
    bit 0 tuser and bit 1 tlast, ``idle`` the clocks before each beat: the
    horizontal blanking before every line's first beat, and the previous
    frame's last horizontal and vertical blanking before the frame's first
    beat, so that back-to-back frames follow the raster of
    :func:`rtl.spec.timing.raster`, one frame every
    :func:`~rtl.spec.timing.frame_clocks` clocks.
    """
    h, w = frame.shape[:2]
    h_total, v_total = timing.raster(w, h)
    ppc = timing.PIXELS_PER_CLOCK
    per_line, line = w // ppc, h_total // ppc
    data = np.frombuffer(frame_to_tb_bytes(frame), np.uint8).reshape(-1, BEAT)
    flags = np.zeros(h * per_line, np.uint8)
    flags[0] = 1
    flags[per_line - 1::per_line] |= 2
    idle = np.zeros(h * per_line, np.uint32)
    idle[::per_line] = line - per_line
    idle[0] = (line - per_line) + (v_total - h) * line
    return data, flags, idle


def check_sequence(valid, ready, data, flags, width_beats=0, height=0, library=None):
    """Run the harness's output checker on a recorded sequence of clocks.

    Returns ``dict(stream_errors, sink_errors, beats, frames)``: the checker
    the harness applies to the design's output, on any stimulus, so that a
    test can show it fails on broken streams.
    """
    lib = library or load_library()
    n = len(valid)
    arrs = [np.ascontiguousarray(a, np.uint8) for a in (valid, ready, flags)]
    d = np.ascontiguousarray(data, np.uint8).reshape(n, BEAT)
    out = np.zeros(4, np.uint64)
    rc = lib.mh_check_sequence(arrs[0], arrs[1], d, arrs[2], n, width_beats, height, out)
    if rc != 0:
        raise ValueError(f"check_sequence: bad arguments (code {rc})")
    return dict(zip(("stream_errors", "sink_errors", "beats", "frames"), map(int, out)))


# -- the harness ---------------------------------------------------------------------------


class CxxSim:
    """One Verilated ``mosse_tracker`` in its C++ harness (low-level API).

    Parameters
    ----------
    width, height : int
        The frame size: the sink's framing check and :meth:`queue_frame`'s
        raster (:func:`rtl.spec.timing.raster`).
    library : ctypes.CDLL or None
        A loaded harness (:func:`load_library`); default: the current design.

    Time passes only inside the calls; in every one the video keeps flowing
    (the source sends what is queued, the sink takes the output). Frames
    given to :meth:`queue_frame` wait in Python until the source has
    presented everything before them, so memory holds about one frame of
    beats. Bad arguments raise one-line ``ValueError``s, a closed harness
    ``RuntimeError``. Use it as a context manager or call :meth:`close`.
    """

    def __init__(self, width, height, *, library=None):
        timing.raster(width, height)          # positive, whole beats
        self.lib = library or load_library()
        self.width, self.height = width, height
        self.frame_clocks = timing.frame_clocks(width, height)
        self.beats_per_frame = width * height // timing.PIXELS_PER_CLOCK
        n = self.lib.mh_counter_count()
        self._names = [self.lib.mh_counter_name(i).decode() for i in range(n)]
        self._counts = np.zeros(n, np.uint64)
        self._h = self.lib.mh_create()
        if not self._h:
            raise RuntimeError("mh_create failed")
        self._pending = deque()
        self._rc(self.lib.mh_sink_config(self._h, width // timing.PIXELS_PER_CLOCK, height),
                 "sink_config")

    # -- plumbing
    def _rc(self, rc, what, port=None, addrs=None):
        """``rc`` unless it is an error code, which becomes one line of exception."""
        if rc >= 0:
            return rc
        if rc == EHANDLE:
            raise RuntimeError(f"{what}: the harness is closed")
        if rc == EPORT:
            raise ValueError(f"{what}: port {port!r} is not one of {PORTS}")
        if rc == EADDR:
            ap = self.lib.mh_bram_aperture(self._h, PORTS.index(port))
            bad = next((int(a) for a in np.atleast_1d(addrs) if a < 0 or a % 4 or a >= ap), None)
            raise ValueError(f"{what}: address {bad!r} is not a word-aligned byte address "
                             f"inside the {ap:#x}-byte {port} port")
        if rc == EARG:
            raise ValueError(f"{what}: bad argument")
        raise RuntimeError(f"{what}: harness error {rc}")

    def close(self):
        """Free the model (idempotent)."""
        if self._h:
            self.lib.mh_free(self._h)
        self._h = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False

    def __del__(self):
        try:
            self.close()
        except Exception:
            pass

    # -- clock, reset, counters
    def counters(self):
        """``dict`` of the harness's counters: ``cycles``; ``frames_in``,
        ``beats_in`` (start-of-frame beats and beats the design took);
        ``frames_out``, ``beats_out`` (output frames complete, beats taken);
        ``stalls`` (source clocks with tvalid and not tready);
        ``sink_errors`` (framing errors), ``stream_errors`` (AXI4-Stream rule
        violations) of the output; ``source_queued`` (beats not yet
        presented); ``sink_pending`` (recorded beats not yet taken);
        ``busy_ns`` (time spent clocking the model)."""
        self._rc(self.lib.mh_counters(self._h, self._counts, len(self._counts)), "counters")
        return dict(zip(self._names, map(int, self._counts)))

    @property
    def cycles(self):
        return self.counters()["cycles"]

    def set_reset(self, aresetn):
        self._rc(self.lib.mh_set_reset(self._h, int(aresetn)), "set_reset")

    def reset(self, clocks=5):
        """aresetn low for ``clocks`` clocks, then high for ``clocks`` more."""
        self.set_reset(0)
        self.step(clocks)
        self.set_reset(1)
        self.step(clocks)

    def irq(self):
        return bool(self._rc(self.lib.mh_irq(self._h), "irq"))

    def step(self, n):
        """Advance ``n`` clocks."""
        self.run(n)

    def run(self, max_clocks, *, irq=False, frames_out=None):
        """Advance up to ``max_clocks`` clocks, stopping early once irq is high
        (``irq=True``) or ``frames_out`` output frames are complete. Returns
        the clocks run; pending frames go to the source on the way."""
        if not isinstance(max_clocks, (int, np.integer)) or max_clocks < 0:
            raise ValueError(f"max_clocks={max_clocks!r} must be an int >= 0")
        mask = (STOP_IRQ if irq else 0) | (STOP_FRAMES_OUT if frames_out is not None else 0)
        done = 0
        while True:
            self._feed()
            m = mask | (STOP_SOURCE_LOW if self._pending else 0)
            n = self._rc(self.lib.mh_run(self._h, max_clocks - done, m, frames_out or 0), "run")
            done += n
            if done >= max_clocks or not (self._pending and self._source_empty()):
                return done

    def run_until_irq(self, max_clocks):
        """Clocks until irq is high (0 if it is), or -1 after ``max_clocks``."""
        n = self.run(max_clocks, irq=True)
        return n if self.irq() else TIMEOUT

    def run_until_frames_out(self, n, max_clocks):
        """Clocks until ``n`` output frames are complete; raises ``TimeoutError``."""
        self.run(max_clocks, frames_out=n)
        if self.counters()["frames_out"] < n:
            raise TimeoutError(f"output frame {n - 1} not complete within {max_clocks} clocks")

    # -- video source
    def push_beats(self, data, flags, idle):
        """Queue beats: ``data`` ``(n, 12)`` uint8 (most significant byte
        first), ``flags`` (bit 0 tuser, bit 1 tlast), ``idle`` clocks before
        each beat."""
        d = np.ascontiguousarray(data, np.uint8).reshape(-1, BEAT)
        f = np.ascontiguousarray(flags, np.uint8)
        i = np.ascontiguousarray(idle, np.uint32)
        if not len(d) == len(f) == len(i):
            raise ValueError(f"push_beats: {len(d)} beats, {len(f)} flags, {len(i)} idle counts")
        self._rc(self.lib.mh_source_push(self._h, d, f, i, len(f)), "push_beats")

    def queue_frame(self, frame):
        """Queue one RGB frame with the raster's blanking (:func:`raster_beats`)."""
        if frame.shape[:2] != (self.height, self.width):
            raise ValueError(f"queue_frame: frame {frame.shape[1]}x{frame.shape[0]} is not "
                             f"{self.width}x{self.height}")
        self._pending.append(frame)
        self._feed()

    def _source_empty(self):
        """Every queued beat has been presented (the last may still wait for tready)."""
        return self.counters()["source_queued"] == 0

    def _feed(self):
        """The next pending frame into the source once it has presented all it holds."""
        if self._pending and self._source_empty():
            self.push_beats(*raster_beats(self._pending.popleft()))

    def sof_cycles(self):
        """Cycle counts at which the design took each start-of-frame beat."""
        n = self._rc(self.lib.mh_sof_cycles(self._h, np.zeros(0, np.uint64), 0), "sof_cycles")
        out = np.zeros(n, np.uint64)
        self._rc(self.lib.mh_sof_cycles(self._h, out, n), "sof_cycles")
        return [int(c) for c in out]

    # -- video sink
    def sink_ready(self, probability=1.0, seed=0):
        """tready high on a seeded random share ``probability`` of the clocks (1: always)."""
        self._rc(self.lib.mh_sink_ready(self._h, float(probability), int(seed)), "sink_ready")

    def sink_record(self, on):
        """Keep the output beats for :meth:`take_beats` (on by default) or only check them."""
        self._rc(self.lib.mh_sink_record(self._h, int(bool(on))), "sink_record")

    def take_beats(self, max_beats=None):
        """``(data (n, 12) uint8, flags (n,) uint8)`` of the output beats recorded
        so far (least significant byte first), removed from the harness."""
        n = self._rc(self.lib.mh_sink_available(self._h), "take_beats")
        n = n if max_beats is None else min(n, max_beats)
        data = np.empty((n, BEAT), np.uint8)
        flags = np.empty(n, np.uint8)
        got = self._rc(self.lib.mh_sink_take(self._h, data, flags, n), "take_beats")
        return data[:got], flags[:got]

    def take_frame(self):
        """The next whole output frame (RGB), or None if fewer beats are recorded."""
        if self._rc(self.lib.mh_sink_available(self._h), "take_frame") < self.beats_per_frame:
            return None
        data, _ = self.take_beats(self.beats_per_frame)
        return tb_bytes_to_frame(data.tobytes(), self.width, self.height)

    # -- AXI4-Lite
    def axil_write(self, addr, data, strb=0xF, timeout=1000):
        """AXI4-Lite write; returns BRESP (0 OKAY .. 3 DECERR) or -1 on timeout."""
        self._check_axil(addr, "axil_write")
        if not isinstance(data, (int, np.integer)) or not 0 <= data <= 0xFFFFFFFF:
            raise ValueError(f"axil_write: data {data!r} is not a 32-bit word")
        rc = self.lib.mh_axil_write(self._h, int(addr), int(data), int(strb), int(timeout))
        return rc if rc == TIMEOUT else self._rc(rc, f"axil_write({addr:#x})")

    def axil_read(self, addr, timeout=1000):
        """AXI4-Lite read; returns ``(RDATA, RRESP)``, RRESP -1 on timeout."""
        self._check_axil(addr, "axil_read")
        word = ctypes.c_uint32(0)
        rc = self.lib.mh_axil_read(self._h, int(addr), ctypes.byref(word), int(timeout))
        if rc != TIMEOUT:
            self._rc(rc, f"axil_read({addr:#x})")
        return int(word.value), rc

    def _check_axil(self, addr, what):
        if not isinstance(addr, (int, np.integer)) or addr < 0 or addr % 4:
            raise ValueError(f"{what}: address {addr!r} is not a word-aligned byte address")

    # -- BRAM ports
    def _port(self, port):
        # an unknown name goes to the C side as -1: its check answers it
        return PORTS.index(port) if port in PORTS else -1

    @staticmethod
    def _addrs(addrs, what):
        """Byte addresses as uint32; ones no uint32 holds become 0xFFFFFFFF,
        outside every port, so that the harness's own check reports them."""
        a = np.atleast_1d(np.asarray(addrs))
        if a.dtype.kind not in "iu":
            raise ValueError(f"{what}: addresses must be integers, not {a.dtype}")
        a = a.astype(np.int64)
        return a, np.ascontiguousarray(np.where((a < 0) | (a > 0xFFFFFFFF), 0xFFFFFFFF, a),
                                       np.uint32)

    def bram_write(self, port, addrs, words, strbs=None):
        """Write ``words`` at byte addresses ``addrs`` of BRAM ``port``, one a clock."""
        orig, a = self._addrs(addrs, "bram_write")
        w = np.ascontiguousarray(np.atleast_1d(words), np.uint32)
        s = np.ascontiguousarray(np.full(len(a), 0xF) if strbs is None else np.atleast_1d(strbs),
                                 np.uint8)
        if not len(a) == len(w) == len(s):
            raise ValueError(f"bram_write: {len(a)} addresses, {len(w)} words, {len(s)} strobes")
        self._rc(self.lib.mh_bram_write(self._h, self._port(port), a, w, s, len(a)),
                 "bram_write", port, orig)

    def bram_read(self, port, addrs):
        """The words at byte addresses ``addrs`` of BRAM ``port`` (uint32 array)."""
        orig, a = self._addrs(addrs, "bram_read")
        out = np.zeros(len(a), np.uint32)
        self._rc(self.lib.mh_bram_read(self._h, self._port(port), a, out, len(a)),
                 "bram_read", port, orig)
        return out

    def bram_aperture(self, port):
        """Bytes of BRAM ``port``'s address range."""
        return self._rc(self.lib.mh_bram_aperture(self._h, self._port(port)), "bram_aperture",
                        port)

    def read32(self, port, addr):
        """One word of BRAM ``port`` (the PS driver's ``BramRead``)."""
        if isinstance(addr, int) and 0 <= addr <= 0xFFFFFFFF:
            v = self.lib.mh_bram_read1(self._h, self._port(port), addr)
            return v if v >= 0 else self._rc(v, "read32", port, addr)
        return int(self.bram_read(port, [addr])[0])     # raises the error

    def write32(self, port, addr, word, strb=0xF):
        """One word into BRAM ``port`` (the PS driver's ``BramWrite``)."""
        if isinstance(addr, int) and 0 <= addr <= 0xFFFFFFFF and isinstance(word, int) \
                and 0 <= word <= 0xFFFFFFFF and isinstance(strb, int) and 0 <= strb <= 0xF:
            self._rc(self.lib.mh_bram_write1(self._h, self._port(port), addr, word, strb),
                     "write32", port, addr)
            return
        self.bram_write(port, [addr], [word], [strb])    # raises the error
