# SPDX-License-Identifier: BSD-2-Clause
"""The plots of a run: precision and success curves per scope, and accuracy
against speed."""

import pathlib

import numpy as np

from ..metrics import PRECISION_THRESHOLDS, SUCCESS_THRESHOLDS
from .aggregate import available_trackers, evaluated_sequences
from .protocol import GROUP_TITLES, HW_FPS, PLOT_ATTRIBUTES

__all__ = ["plot_curves", "plot_speed", "write_plots"]

# Colour, line style and width per tracker: ours solid and warm, peers dashed.
_STYLE = {"mosse4k-hw": ("#d62728", "-", 2.4), "mosse4k-hw-nogate": ("#ff7f0e", "-", 1.6),
          "mosse4k-float": ("#8c564b", ":", 2.0), "mosse4k-rtl": ("#e377c2", "-", 1.6),
          "opencv-mosse": ("#1f77b4", "--", 1.5), "opencv-kcf": ("#17becf", "--", 1.5),
          "opencv-csrt": ("#2ca02c", "--", 1.5), "opencv-mil": ("#7f7f7f", "--", 1.5),
          "nanotrack": ("#9467bd", "-.", 1.8)}


def _curves(results, name, seq_names):
    """Mean precision and success curves of ``name`` over ``seq_names``
    (None, None when it ran on none of them)."""
    seqs = results["trackers"][name]["sequences"]
    pcs = [seqs[s]["precision_curve"] for s in seq_names if s in seqs]
    scs = [seqs[s]["success_curve"] for s in seq_names if s in seqs]
    if not pcs:
        return None, None
    return np.mean(pcs, axis=0), np.mean(scs, axis=0)


def plot_curves(results, seq_names, title, path):
    """Mean precision and success curves of every tracker over ``seq_names``."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, (ap, asu) = plt.subplots(1, 2, figsize=(12, 4.6))
    rows = []
    for name in available_trackers(results):
        pc, sc = _curves(results, name, seq_names)
        if pc is not None:
            rows.append((name, pc, sc))
    for ax, idx, xs, key, xl in ((ap, 1, PRECISION_THRESHOLDS, lambda c: c[20],
                                  "location error threshold (px)"),
                                 (asu, 2, SUCCESS_THRESHOLDS, lambda c: c.mean(),
                                  "overlap threshold (IoU)")):
        for row in sorted(rows, key=lambda r: -key(r[idx])):
            name, c = row[0], row[idx]
            colour, ls, lw = _STYLE.get(name, (None, "-", 1.2))
            ax.plot(xs, c, color=colour, ls=ls, lw=lw, label=f"{name} [{key(c):.3f}]",
                    zorder=3 if name == "mosse4k-hw" else 2)
        ax.set_xlabel(xl)
        ax.set_ylim(0, 1.02)
        ax.set_xlim(xs[0], xs[-1])
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, loc="lower right" if idx == 1 else "lower left")
    ap.axvline(20, color="k", lw=0.6, ls=":")
    ap.set_ylabel("precision")
    asu.set_ylabel("success rate")
    ap.set_title(f"Precision plots of OPE: {title}", fontsize=10)
    asu.set_title(f"Success plots of OPE: {title}", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)


def plot_speed(results, path):
    """Mean AUC against FPS (log scale), with the hardware's rate."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(7, 4.4))
    for name in available_trackers(results):
        m = results["trackers"][name]["mean"]
        if m.get("fps") and m.get("auc") is not None:
            colour = _STYLE.get(name, (None,))[0]
            ax.scatter(m["fps"], m["auc"], color=colour, s=40, zorder=3)
            # The gate variants sit on top of each other: label one below.
            off = (4, -16) if name == "mosse4k-hw-nogate" else (4, 4)
            ax.annotate(f"{name}\n({m['fps']:.0f} fps)", (m["fps"], m["auc"]), fontsize=7,
                        xytext=off, textcoords="offset points")
    hw = [n for n in ("mosse4k-hw", "mosse4k-rtl") if n in available_trackers(results)]
    for name in hw[:1]:
        m = results["trackers"][name]["mean"]
        if m.get("auc") is not None:
            ax.scatter(HW_FPS, m["auc"], marker="*", s=160,
                       color=_STYLE.get(name, ("k",))[0], zorder=4)
            ax.annotate(f"{name} in the PL\n({HW_FPS:.0f} fps, 4K)", (HW_FPS, m["auc"]),
                        fontsize=7, xytext=(9, 4), textcoords="offset points")
    ax.set_xscale("log")
    ax.set_xlabel("frames per second (tracker time only; this machine's CPU, "
                  "star: hardware at 148.5 MHz)", fontsize=8)
    ax.set_ylabel("mean success AUC (all sequences)")
    ax.grid(alpha=0.3, which="both")
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)


def write_plots(results, out):
    """All plots into ``out``; returns the file names written, in order."""
    out = pathlib.Path(out)
    files = []
    if not available_trackers(results) or not evaluated_sequences(results):
        return files
    plot_curves(results, evaluated_sequences(results), "all sequences", out / "overall.png")
    files.append("overall.png")
    for g, fname in (("synthetic", "synthetic.png"), ("real", "real.png")):
        seqs = evaluated_sequences(results, g) + (evaluated_sequences(results, "real-uw") if g == "real" else [])
        if seqs:
            title = GROUP_TITLES[g] + (" + underwater-ized" if g == "real" and
                                       evaluated_sequences(results, "real-uw") else "")
            plot_curves(results, seqs, title, out / fname)
            files.append(fname)
    for a in PLOT_ATTRIBUTES:
        seqs = evaluated_sequences(results, attribute=a)
        if seqs:
            plot_curves(results, seqs, f"{a.replace('_', ' ')} ({len(seqs)} sequences)",
                        out / f"attr_{a}.png")
            files.append(f"attr_{a}.png")
    plot_speed(results, out / "speed.png")
    files.append("speed.png")
    return files
