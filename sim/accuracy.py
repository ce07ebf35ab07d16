# SPDX-License-Identifier: BSD-2-Clause
"""Error of the bit-exact model against float64, stage by stage.

Both pipelines see the same integer grey windows at the same positions, so
the figures measure the fixed-point arithmetic alone (not the grey weights).
The float side follows ``sw_ps/float_ref.py`` (the float reference tracker's
arithmetic); the fixed side is the bit-exact model's functions.

``python -m sim.accuracy`` prints the table that ``docs/fixed_point.md``
quotes.
"""

import argparse
import json

import numpy as np

from rtl.cmul_model import cmul_model, expand_half
from rtl.fft.model import fft2d
from rtl.spec.gauss import gauss_spectrum
from rtl.spec.params import FixedParams
from rtl.peak_model import peak_model, psr_model
from rtl.preproc_model import preprocess
from rtl.stream.grey_model import grey_units
from sw_ps.float_ref import fft_scaled, filter_from_ab, preprocess_float, psr_float, response_float
from sw_ps.init import dequantise, init_filter
from .model import FixedTracker

__all__ = ["measure", "STAGES"]

#: The stages of the error budget (:func:`measure`'s ``budget``): each one
#: alone in fixed point, the others in float64, as its error in the response.
STAGES = ("preprocessing", "forward FFT", "filter Hc", "product and inverse FFT")


def _deq(a, frac):
    return dequantise(a, frac)


def _budget(out, p, r_f, r_q, x_q, fr, fi, trk, F_f, H_f):
    """One frame's error budget: the response error of each stage alone
    (the stage in fixed point, what comes before and after it in float64 on
    the fixed stage's output), the tie margin (float response: the peak
    less the second largest value anywhere, the gap the whole chain's error
    must stay inside for the peak not to move) and that margin over the
    whole chain's largest response error."""
    x_d = x_q / 2.0 ** p.fft_frac
    F_d = (fr + 1j * fi) / 2.0 ** p.fft_frac
    hr, hi = expand_half(trk.h_re, trk.h_im, p)
    H_d = _deq(hr, p.h_frac) + 1j * _deq(hi, p.h_frac)
    pr, pi, _ = cmul_model(fr, fi, trk.h_re, trk.h_im, p)
    rr, _, _ = fft2d(pr, pi, p, inverse=True)
    errs = {
        "preprocessing": response_float(fft_scaled(x_d, p), H_f, p) - r_f,
        "forward FFT": response_float(F_d, H_f, p) - response_float(fft_scaled(x_d, p), H_f, p),
        "filter Hc": response_float(F_f, H_d, p) - r_f,
        "product and inverse FFT": rr / 2.0 ** p.fft_frac - response_float(F_d, H_d, p),
    }
    for st, e in errs.items():
        out["budget"][st] = max(out["budget"][st], float(np.abs(e).max()))
    top = np.sort(r_f.ravel())[-2:]
    margin = float(top[1] - top[0])
    out["tie_margin"].append(margin)
    out["tie_ratio"].append(margin / max(float(np.abs(r_q - r_f).max()), 1e-300))


def measure(scene, frames=20, params=None):
    """Run both arithmetics along the bit-exact model's trajectory.

    Returns
    -------
    dict of error figures (floats), each the worst over the frames unless
    named ``mean``.
    """
    p = params or FixedParams()
    trk = FixedTracker(p)
    f0 = scene.frame(0)
    trk.init(f0, scene.box(0))
    # Same float A, B as the PS produced; quantised copy is the tracker's.
    patch = trk.patch(f0, *trk.pos)
    a_f, b_f = init_filter(patch, p, trk.init_config)
    hw = p.half_w
    g_s = gauss_spectrum(p)
    eta = 2.0 ** -p.eta_shift
    out = dict(pre_max_abs=0.0, fft_max_abs=0.0, h_rel_median=[], h_rel_p99=[],
               h_sae=[], resp_sae=[], resp_max_abs=0.0, psr_rel=0.0, a_rel_max=0.0,
               b_rel_max=0.0, peak_index_mismatches=0, tie_margin=[], tie_ratio=[],
               budget={st: 0.0 for st in STAGES})

    def h_err(hr, hi, a, b):
        hf = filter_from_ab(a, b, p)[:, :hw]
        hq = _deq(hr, p.h_frac) + 1j * _deq(hi, p.h_frac)
        rel = np.abs(hq - hf) / np.maximum(np.abs(hf), 1e-300)
        big = np.abs(hf) > 1e-6 * np.abs(hf).max()
        out["h_rel_median"].append(float(np.median(rel[big])))
        out["h_rel_p99"].append(float(np.percentile(rel[big], 99)))
        out["h_sae"].append(float(np.sum(np.abs(hq - hf)) / np.sum(np.abs(hf))))

    h_err(trk.h_re, trk.h_im, a_f, b_f)
    for k in range(1, min(frames, len(scene))):
        frame = scene.frame(k)
        cx, cy = trk.pos
        win = trk._window(frame, cx, cy)
        x_q, _ = preprocess(win, p)
        x_f = preprocess_float(grey_units(win, p.grey_bits), p)
        out["pre_max_abs"] = max(out["pre_max_abs"],
                                 float(np.abs(x_q / 2.0 ** p.fft_frac - x_f).max()))
        fr, fi, _ = fft2d(x_q, np.zeros_like(x_q), p)
        F_f = fft_scaled(x_f, p)
        out["fft_max_abs"] = max(out["fft_max_abs"],
                                 float(np.abs((fr + 1j * fi) / 2.0 ** p.fft_frac - F_f).max()))
        pr, pi, _ = cmul_model(fr, fi, trk.h_re, trk.h_im, p)
        rr, _, _ = fft2d(pr, pi, p, inverse=True)
        r_f = response_float(F_f, filter_from_ab(a_f, b_f, p), p)
        r_q = rr / 2.0 ** p.fft_frac
        _budget(out, p, r_f, r_q, x_q, fr, fi, trk, F_f, filter_from_ab(a_f, b_f, p))
        out["resp_sae"].append(float(np.abs(r_q - r_f).sum()))
        out["resp_max_abs"] = max(out["resp_max_abs"], float(np.abs(r_q - r_f).max()))
        py, px, peak = peak_model(rr)
        psr_q, _ = psr_model(rr, py, px, p)
        fy, fx, _, psr_fl = psr_float(r_f, p)
        out["peak_index_mismatches"] += int((fy, fx) != (py, px))
        if psr_fl > 0:
            out["psr_rel"] = max(out["psr_rel"], abs(psr_q / 2.0 ** p.psr_frac - psr_fl) / psr_fl)
        # advance the fixed tracker (its own decision), then update float A, B
        res = trk.step(frame)
        win2 = trk._window(frame, res.cx, res.cy)
        F2 = fft_scaled(preprocess_float(grey_units(win2, p.grey_bits), p), p)
        a_f = (1 - eta) * a_f + eta * g_s * np.conj(F2)
        b_f = (1 - eta) * b_f + eta * np.abs(F2) ** 2
        a_q = _deq(trk.a_re, p.coef_frac) + 1j * _deq(trk.a_im, p.coef_frac)
        b_q = _deq(trk.b, p.coef_frac)
        out["a_rel_max"] = max(out["a_rel_max"], float(np.abs(a_q - a_f[:, :hw]).max()
                                                       / np.abs(a_f).max()))
        out["b_rel_max"] = max(out["b_rel_max"], float(np.abs(b_q - b_f[:, :hw]).max()
                                                       / np.abs(b_f).max()))
        h_err(trk.h_re, trk.h_im, a_f, b_f)
    res = dict(out)
    for key in ("h_rel_median", "h_rel_p99", "h_sae"):
        res[key] = max(out[key])
    res["tie_margin"] = min(out["tie_margin"])
    res["tie_ratio"] = min(out["tie_ratio"])
    res["resp_sae_mean"] = float(np.mean(out["resp_sae"]))
    res["resp_sae"] = max(out["resp_sae"])
    res["frames"] = min(frames, len(scene))
    return res


def main(argv=None):
    from .scenes import DEFAULT_SEQUENCE, get_scene
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sequence", default=DEFAULT_SEQUENCE)
    ap.add_argument("--frames", type=int, default=20)
    ap.add_argument("--width", type=int, default=3840)
    ap.add_argument("--height", type=int, default=2160)
    ap.add_argument("--twiddle-width", type=int, default=None)
    ap.add_argument("--otb", metavar="DIR", help="a real sequence's folder (OTB layout) instead "
                    "of --sequence")
    a = ap.parse_args(argv)
    p = FixedParams()
    if a.twiddle_width:
        p = p.replace(twiddle_width=a.twiddle_width)
    if a.otb:
        from .otb import OtbSequence
        scene = OtbSequence(a.otb, max_frames=a.frames)
    else:
        scene = get_scene(a.sequence, width=a.width, height=a.height, frames=a.frames)
    r = measure(scene, a.frames, p)
    print(json.dumps(r, indent=2))
    return r


if __name__ == "__main__":
    main()
