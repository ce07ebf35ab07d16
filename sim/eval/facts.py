# SPDX-License-Identifier: BSD-2-Clause
"""The figures and the comparative words of a run, by key, for the report
template (:mod:`sim.eval.report`).

A key is ``KIND|ARG|...``; every value is computed from the results, and a
key the results cannot answer raises :class:`KeyError` naming it (no
placeholder text: a page with a silent "n/a" in a sentence is wrong).
"""

from collections.abc import Mapping

import numpy as np

from .aggregate import available_trackers, evaluated_sequences
from .protocol import DEFAULT_PSR_THRESHOLD, HW_FPS
from .tables import fmt_fps

__all__ = ["Facts", "LEVEL"]

#: AUCs closer than this are "level with" each other in the wording.
LEVEL = 0.01
#: Centre error (px) beyond which a tracker counts as "off" the target.
OFF_PX = 20


def _ordinal(i):
    suffix = {1: "st", 2: "nd", 3: "rd"}.get(i if i < 20 else i % 10, "th")
    return f"{i}{suffix}"


def _compare(a, b):
    """The word for ``a`` against ``b`` (AUCs)."""
    return "level with" if abs(a - b) < LEVEL else ("above" if a > b else "below")


class Facts(Mapping):
    """Read-only mapping of template keys to text, computed from ``results``.

    Keys (SCOPE is ``all``, a group, an attribute or a sequence name):

    * ``p20|T|SCOPE``, ``auc|T|SCOPE``, ``fps|T|SCOPE``, ``fail|T|SCOPE``
      (failures), ``gated|T|SCOPE``: tracker T's figure;
    * ``tracked|SEQ``: the frames of SEQ after the first;
    * ``off|T|SEQ``: the first frame more than 20 px off, or "never";
    * ``lost|SEQ``: which trackers were ever more than 20 px off on SEQ
      ("every tracker", "none", or the names);
    * ``rank|T|SCOPE`` ("2nd of 8" by AUC), ``best|SCOPE``,
      ``cmp|A|B|SCOPE`` ("above", "below", "level with": within
      :data:`LEVEL`), ``vs|T|S1|S2`` (T on S1 against T on S2),
      ``maxdiff|A|B`` (largest per-sequence AUC difference), ``costs|A|B``
      (what A's arithmetic costs against B's, in words);
    * ``bestof|T|A,B,...``: the scope among A, B, ... where T ranks best;
    * ``slowest|N|SCOPE``: the N slowest peers (not ours) with their FPS;
    * ``psr|T|clear|Q``, ``psr|T|occluded|Q``: percentile Q of T's PSR on
      synthetic frames with the target visible and tracked / at least half
      hidden; ``psrsep|T``: whether those two ranges overlap;
    * ``sweep|METRIC|ROW|SCOPE`` (METRIC p20, auc or gated; ROW as in
      ``psr_sweep.by_threshold`` or ``chosen``), ``sweepcmp|ROW|ROW|SCOPE``,
      ``sweepbest|SCOPE``, ``sweepmoves|higher``;
    * ``nseq|GROUP``, ``meanshift|D|GROUP`` (the mean's move when one
      sequence moves by D);
    * ``chosen``, ``default``, ``hwfps``;
    * keys without ``|``: the ``blocks`` given (tables, run lines).

    Parameters
    ----------
    results : dict
        A results.json.
    blocks : dict, optional
        Ready text by name.
    """

    def __init__(self, results, blocks=None):
        self.r = results
        self.blocks = dict(blocks or {})

    def __iter__(self):
        # Only the blocks are enumerable; the computed keys are open-ended.
        return iter(self.blocks)

    def __len__(self):
        return len(self.blocks)

    def __getitem__(self, key):
        if key in self.blocks:
            return self.blocks[key]
        if "|" not in key and key not in self._SIMPLE:
            raise KeyError(f"report template key {key!r}: no such block or figure "
                           f"(blocks: {', '.join(sorted(self.blocks))})")
        try:
            return self._lookup(key.split("|"))
        except (KeyError, IndexError, TypeError, ValueError) as e:
            what = e.args[0] if e.args else type(e).__name__
            raise KeyError(f"report template key {key!r}: the results have no {what!r}") \
                from None

    # -- scopes ----------------------------------------------------------

    def scope(self, name, scope):
        """Tracker ``name``'s score entry for ``scope``."""
        t = self.r["trackers"][name]
        if not t.get("available"):
            raise KeyError(f"{name} (not run)")
        if scope == "all":
            return t["mean"]
        for part in ("groups", "attributes", "sequences"):
            if scope in t.get(part, {}):
                return t[part][scope]
        raise KeyError(f"{name}|{scope}")

    def ranked(self, scope):
        """``[(tracker, auc)]`` by AUC, best first, of the trackers with a
        score for ``scope``."""
        vals = []
        for n in available_trackers(self.r):
            try:
                v = self.scope(n, scope)
            except KeyError:
                continue
            if v.get("auc") is not None:
                vals.append((n, v["auc"]))
        if not vals:
            raise KeyError(f"scores for {scope}")
        return sorted(vals, key=lambda x: -x[1])

    def _metric(self, kind, name, scope):
        if kind == "gated" and scope == "all":
            return str(self.r["trackers"][name]["gated_frames"])
        field = dict(p20="precision_20", auc="auc", fps="fps", fail="failures",
                     gated="gated_frames")[kind]
        x = self.scope(name, scope)[field]
        if x is None:
            raise KeyError(f"{field} of {name}|{scope}")
        if kind == "fps":
            return fmt_fps(x)
        return str(x) if kind in ("fail", "gated") else f"{x:.3f}"

    def first_off(self, name, seq):
        """0-based index of the first frame more than 20 px off, or None."""
        err = self.scope(name, seq)["center_error_px"]
        return next((i for i, e in enumerate(err) if e > OFF_PX), None)

    # -- lookup ----------------------------------------------------------

    def _lookup(self, k):
        kind = k[0]
        if len(k) == 1:
            return getattr(self, self._SIMPLE[kind])()
        if kind in ("p20", "auc", "fps", "fail", "gated"):
            return self._metric(kind, k[1], k[2])
        handler = getattr(self, f"_k_{kind}", None)
        if handler is None:
            raise KeyError(f"key kind {kind}")
        return handler(*k[1:])

    # Keys without arguments, by the method that computes them.
    _SIMPLE = {"hwfps": "_hwfps", "chosen": "_chosen", "default": "_default"}

    @staticmethod
    def _hwfps():
        return f"{HW_FPS:.0f}"

    def _chosen(self):
        return f"{self.r['psr_sweep']['chosen']:g}"

    @staticmethod
    def _default():
        return f"{DEFAULT_PSR_THRESHOLD:g}"

    def _k_tracked(self, seq):
        return str(self.r["sequences"][seq]["frames"] - 1)

    def _k_off(self, name, seq):
        i = self.first_off(name, seq)
        return "never" if i is None else f"frame {i + 1}"

    def _k_lost(self, seq):
        names = [n for n in available_trackers(self.r) if seq in self.r["trackers"][n]
                 ["sequences"]]
        lost = [n for n in names if self.first_off(n, seq) is not None]
        if not names:
            raise KeyError(f"trackers on {seq}")
        if len(lost) == len(names):
            return "every tracker"
        if not lost:
            return "no tracker"
        kept = [f"`{n}`" for n in names if n not in lost]
        return f"every tracker but {', '.join(kept)}" if len(kept) <= 2 else \
            ", ".join(f"`{n}`" for n in lost)

    def _k_rank(self, name, scope):
        order = [n for n, _ in self.ranked(scope)]
        return f"{_ordinal(order.index(name) + 1)} of {len(order)}"

    def _k_best(self, scope):
        n, v = self.ranked(scope)[0]
        return f"`{n}` ({v:.3f})"

    def _k_cmp(self, a, b, scope):
        return _compare(self.scope(a, scope)["auc"], self.scope(b, scope)["auc"])

    def _k_vs(self, name, s1, s2):
        return _compare(self.scope(name, s1)["auc"], self.scope(name, s2)["auc"])

    def _pairs(self, a, b):
        sa, sb = self.r["trackers"][a]["sequences"], self.r["trackers"][b]["sequences"]
        pairs = [(s, sa[s]["auc"] - sb[s]["auc"]) for s in sa if s in sb]
        if not pairs:
            raise KeyError(f"sequences of both {a} and {b}")
        return pairs

    def _k_maxdiff(self, a, b):
        s, d = max(self._pairs(a, b), key=lambda x: abs(x[1]))
        return f"{abs(d):.3f} ({s})"

    def _k_costs(self, a, b):
        d = self.scope(a, "all")["auc"] - self.scope(b, "all")["auc"]
        if abs(d) < LEVEL:
            return "costs no measurable accuracy on these sequences"
        return (f"costs {-d:.3f} mean AUC on these sequences" if d < 0 else
                f"costs no accuracy on these sequences (its mean AUC is {d:.3f} higher)")

    def _k_bestof(self, name, scopes):
        cands = []
        for sc in scopes.split(","):
            order = [n for n, _ in self.ranked(sc)]
            cands.append((order.index(name) / len(order), -self.scope(name, sc)["auc"], sc))
        sc = min(cands)[2]
        return f"{sc.replace('_', ' ')} ({self._metric('auc', name, sc)}, " \
            f"{self._k_rank(name, sc)})"

    def _k_slowest(self, count, scope):
        ours = {"mosse4k-hw", "mosse4k-hw-nogate", "mosse4k-float", "mosse4k-rtl"}
        peers = [(self.scope(n, scope)["fps"], n) for n in available_trackers(self.r)
                 if n not in ours and self.scope(n, scope).get("fps")]
        if len(peers) < int(count):
            raise KeyError(f"{count} peers with an FPS on {scope}")
        return " and ".join(f"{fmt_fps(v)} fps (`{n}`)" for v, n in sorted(peers)[:int(count)])

    def _k_nseq(self, group):
        return str(len(evaluated_sequences(self.r, group)))

    def _k_meanshift(self, delta, group):
        n = len(evaluated_sequences(self.r, group))
        if not n:
            raise KeyError(f"sequences of {group}")
        return f"{float(delta) / n:.2f}"

    # -- the PSR and the sweep -------------------------------------------

    def psr_pool(self, name, state):
        """PSRs of ``name`` over the synthetic frames in ``state``: ``clear``
        (target fully visible and tracked within 20 px) or ``occluded``
        (at least half hidden)."""
        pool = []
        for s, v in self.r["trackers"][name]["sequences"].items():
            occ = self.r["sequences"][s].get("occlusion")
            if occ is None or "psr" not in v:
                continue
            # psr[i] is the PSR of frame i + 1 (frame 0 is the initial box).
            for k, psr in enumerate(v["psr"], start=1):
                if state == "clear" and occ[k] == 0 and v["center_error_px"][k] <= OFF_PX:
                    pool.append(psr)
                elif state == "occluded" and occ[k] >= 0.5:
                    pool.append(psr)
        if not pool:
            raise KeyError(f"{state} frames with a PSR of {name}")
        return pool

    def _k_psr(self, name, state, q):
        if state not in ("clear", "occluded"):
            raise KeyError(f"PSR state {state}")
        return f"{np.percentile(self.psr_pool(name, state), float(q)):.1f}"

    def _k_psrsep(self, name):
        clear5 = np.percentile(self.psr_pool(name, "clear"), 5)
        occ95 = np.percentile(self.psr_pool(name, "occluded"), 95)
        return ("the two ranges do not overlap" if occ95 < clear5 else
                "the two ranges overlap (the occluded frames' 95th percentile is above the "
                "clear frames' 5th)")

    def sweep_row(self, row):
        """A row of ``psr_sweep.by_threshold`` (``chosen``: the run's own)."""
        sw = self.r["psr_sweep"]
        return sw["by_threshold"][row.replace("chosen", f"{sw['chosen']:g}")]

    @staticmethod
    def sweep_scope(e, scope):
        """A sweep row's score entry for ``scope``."""
        if scope == "all":
            return e["mean"]
        for key in ("groups", "attributes", "sequences"):
            if scope in e[key]:
                return e[key][scope]
        raise KeyError(scope)

    def _k_sweep(self, metric, row, scope):
        e = self.sweep_row(row)
        if metric == "gated":
            return f"{100 * e['gated_share']:.1f} %"
        return f"{self.sweep_scope(e, scope)[dict(p20='precision_20', auc='auc')[metric]]:.3f}"

    def _k_sweepcmp(self, a, b, scope):
        return _compare(self.sweep_scope(self.sweep_row(a), scope)["auc"],
                        self.sweep_scope(self.sweep_row(b), scope)["auc"])

    def _k_sweepbest(self, scope):
        rows = [e for e in self.r["psr_sweep"]["by_threshold"].values() if not e["hold"]]
        best = max(rows, key=lambda e: self.sweep_scope(e, scope)["auc"])
        return f"{best['threshold']:g} (AUC {self.sweep_scope(best, scope)['auc']:.3f})"

    def _k_sweepmoves(self, which):
        """How often the thresholds above the chosen one move a sequence's
        AUC by more than 0.02 against the gate off, up and down."""
        if which != "higher":
            raise KeyError(f"sweepmoves|{which}")
        sw = self.r["psr_sweep"]
        base = sw["by_threshold"]["0"]["sequences"]
        up = down = 0
        for e in sw["by_threshold"].values():
            if e["hold"] or e["threshold"] <= sw["chosen"]:
                continue
            for s, v in e["sequences"].items():
                d = v["auc"] - base[s]["auc"]
                up, down = up + (d > 0.02), down + (d < -0.02)
        return f"{up} gain(s) and {down} loss(es)"
