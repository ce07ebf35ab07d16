# SPDX-License-Identifier: BSD-2-Clause
"""FFT accuracy against ``numpy.fft`` as SQNR (dB), over data and twiddle
widths: the table of ``docs/fft.md``.

Input: seeded uniform random complex samples over +-1/4 of full scale
(Q.(width-2)), so that no configuration saturates; the reference is numpy's
double-precision transform of the same integer input, scaled by 1/N like
the core's default schedule. The error is the bit-exact model's output
against it, which the RTL reproduces exactly.
"""

import argparse
import json

import numpy as np

from rtl.fft.model import bitrev, fft1d, fft2d

__all__ = ["sqnr_1d", "sqnr_2d", "table"]

WIDTHS = (16, 18, 24, 32)
TWIDDLES = (16, 18, 25)


def _db(ref, got):
    return float(10 * np.log10(np.sum(np.abs(ref) ** 2) / np.sum(np.abs(got - ref) ** 2)))


def sqnr_1d(n, width, tw, rounding="convergent", seed=1, batch=64):
    rng = np.random.default_rng(seed)
    lim = 1 << (width - 3)
    re = rng.integers(-lim, lim, (batch, n))
    im = rng.integers(-lim, lim, (batch, n))
    x, y, _ = fft1d(re, im, n, width=width, twiddle_width=tw, scaling=(1,) * (n.bit_length() - 1),
                    rounding=rounding)
    got = (x + 1j * y)[:, bitrev(n)]
    return _db(np.fft.fft(re + 1j * im, axis=1) / n, got)


class _P:
    def __init__(self, w, h, width, tw, rounding):
        self.win_w, self.win_h, self.fft_width, self.twiddle_width = w, h, width, tw
        self.row_scaling = (1,) * (w.bit_length() - 1)
        self.col_scaling = (1,) * (h.bit_length() - 1)
        self.fft_rounding = rounding


def sqnr_2d(w, h, width, tw, rounding="convergent", seed=2, blocks=4):
    rng = np.random.default_rng(seed)
    lim = 1 << (width - 3)
    p = _P(w, h, width, tw, rounding)
    ref_all, got_all = [], []
    for _ in range(blocks):
        re = rng.integers(-lim, lim, (h, w))
        im = rng.integers(-lim, lim, (h, w))
        x, y, _ = fft2d(re, im, p)
        ref_all.append(np.fft.fft2(re + 1j * im) / (w * h))
        got_all.append(x + 1j * y)
    return _db(np.array(ref_all), np.array(got_all))


def table(n=64):
    rows = []
    for width in WIDTHS:
        row = {"width": width}
        for tw in TWIDDLES:
            if tw > width + 2:
                continue
            row[f"1d_tw{tw}"] = round(sqnr_1d(n, width, tw), 1)
            row[f"2d_tw{tw}"] = round(sqnr_2d(n, n, width, tw), 1)
        rows.append(row)
    return rows


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=64)
    ap.add_argument("--json", default=None, help="also write the table here")
    a = ap.parse_args(argv)
    rows = table(a.n)
    print(f"SQNR (dB) of the {a.n}-point 1-D core and the {a.n}x{a.n} 2-D transform, "
          f"convergent rounding, 1/2 per stage")
    hdr = "| data width | " + " | ".join(f"1-D tw{t} | 2-D tw{t}" for t in TWIDDLES) + " |"
    print(hdr)
    print("|" + "---|" * (1 + 2 * len(TWIDDLES)))
    for r in rows:
        cells = []
        for t in TWIDDLES:
            cells += [str(r.get(f"1d_tw{t}", "-")), str(r.get(f"2d_tw{t}", "-"))]
        print(f"| {r['width']} | " + " | ".join(cells) + " |")
    if a.json:
        with open(a.json, "w") as f:
            json.dump(rows, f, indent=1)
    return rows


if __name__ == "__main__":
    main()
