# SPDX-License-Identifier: BSD-2-Clause
"""Shared cocotb test-bench pieces: pause patterns and the FFT stream TB."""

import itertools

import cocotb
import numpy as np
from cocotb.clock import Clock
from cocotb.triggers import ClockCycles, RisingEdge
from cocotbext.axi import AxiStreamBus, AxiStreamFrame, AxiStreamSink, AxiStreamSource

__all__ = ["pauses", "FftTB"]


def pauses(kind, prng, *, p=0.35, bursty=(13, 7)):
    """Idle / back-pressure pattern generators (True = pause), for cocotbext-axi's
    ``set_pause_generator``; ``None`` (for ``"none"`` and ``"always"``) never pauses.

    ``random`` pauses with probability ``p``; ``bursty`` repeats ``bursty[0]``
    clocks of traffic and ``bursty[1]`` of pause; ``alternate`` and ``slow`` are
    fixed 1-of-2 and 2-of-3 pauses; ``gaps`` breaks short runs of traffic with
    gaps of many lengths, some very long. ``prng`` is a ``random.Random``.
    """
    if kind in ("none", "always"):
        return None
    if kind == "random":
        return (prng.random() < p for _ in itertools.count())
    if kind == "bursty":
        return itertools.cycle([0] * bursty[0] + [1] * bursty[1])
    if kind == "alternate":
        return itertools.cycle([1, 0])
    if kind == "slow":
        return itertools.cycle([1, 1, 0])
    if kind == "gaps":
        def gen():
            for g in itertools.cycle([1, 1000, 2, 10000, 3, 5, 8, 13, 31, 100, 7, 300]):
                yield from [0] * prng.randrange(1, 60)
                yield from [1] * g
        return gen()
    raise ValueError(f"unknown pause pattern {kind!r}")


class FftTB:
    """AXI4-Stream driver and checker of an FFT top (see ``wrappers.AxisFFT``).

    ``model(re, im, inverse)`` returns the expected ``(re, im, overflow)`` for a
    batch of frames of ``n`` samples each (re, im shaped ``(frames, n)``).
    """

    def __init__(self, dut, n, width, model):
        self.dut = dut
        self.n = n
        self.w = width
        self._model = model
        cocotb.start_soon(Clock(dut.clk, 10, unit="ns").start())
        self.source = AxiStreamSource(AxiStreamBus.from_prefix(dut, "s_axis"), dut.clk, dut.rst,
                                      byte_lanes=1)
        self.sink = AxiStreamSink(AxiStreamBus.from_prefix(dut, "m_axis"), dut.clk, dut.rst,
                                  byte_lanes=1)

    def stamp_handshakes(self):
        """Start recording the clock number of every input and output
        handshake; returns the two lists, filled as the test runs."""
        t_in, t_out = [], []

        async def watch():
            cycle = 0
            dut = self.dut
            while True:
                await RisingEdge(dut.clk)
                cycle += 1
                if dut.s_axis_tvalid.value and dut.s_axis_tready.value:
                    t_in.append(cycle)
                if dut.m_axis_tvalid.value and dut.m_axis_tready.value:
                    t_out.append(cycle)

        cocotb.start_soon(watch())
        return t_in, t_out

    async def reset(self):
        self.dut.rst.value = 1
        self.dut.clear.value = 0
        await ClockCycles(self.dut.clk, 3)
        self.dut.rst.value = 0
        await RisingEdge(self.dut.clk)

    def pack(self, re, im):
        mask = (1 << self.w) - 1
        return [(int(a) & mask) | ((int(b) & mask) << self.w) for a, b in zip(re, im)]

    def unpack(self, words):
        mask = (1 << self.w) - 1
        half = 1 << (self.w - 1)
        re = [((x & mask) ^ half) - half for x in words]
        im = [(((x >> self.w) & mask) ^ half) - half for x in words]
        return np.array(re), np.array(im)

    def model(self, re, im, inverse):
        return self._model(re, im, inverse)

    async def run(self, re, im, inverse):
        for t in range(re.shape[0]):
            await self.source.send(AxiStreamFrame(self.pack(re[t], im[t]),
                                                  tuser=[int(inverse)] * self.n))
        x, y, over = self.model(re, im, inverse)
        for t in range(re.shape[0]):
            frame = await self.sink.recv(compact=False)
            assert len(frame.tdata) == self.n, f"transform {t}: {len(frame.tdata)} samples"
            gr, gi = self.unpack(frame.tdata)
            np.testing.assert_array_equal(gr, x[t], err_msg=f"re of transform {t}")
            np.testing.assert_array_equal(gi, y[t], err_msg=f"im of transform {t}")
            assert all(u == int(inverse) for u in frame.tuser)
        return over
