# SPDX-License-Identifier: BSD-2-Clause
"""results.md and docs/evaluation.md.

The page's prose is ``report_template.md`` next to this file: sections that
are rendered when the run has what they talk about (:data:`NEEDS`), with
``${KEY}`` placeholders filled from :class:`~sim.eval.facts.Facts`, which
computes every figure and comparative word from the results and raises
:class:`KeyError` naming a key the results cannot answer.
"""

import json
import pathlib
import re
import shutil
import string

from ..underwater import DEFAULT_ATTRIBUTES as UW_ATTRIBUTES
from .aggregate import available_trackers, evaluated_sequences
from .facts import Facts
from .plots import write_plots
from .protocol import (DEFAULT_PSR_THRESHOLD, GROUP_TITLES, GROUPS, HW_CLOCK_HZ,
                       HW_CYCLES_PER_FRAME, HW_FPS, HW_FPS_KEY, PLOT_ATTRIBUTES, RTL_NAME,
                       RTL_REFERENCE)
from .registry import TRACKERS
from .tables import (attribute_table, error_list, reference_table, rtl_cycles_text,
                     rtl_summary, rtl_table, sequence_table, summary_table, sweep_changes,
                     sweep_table)

__all__ = ["render_markdown", "write_outputs", "render_docs", "write_docs", "NEEDS",
           "TEMPLATE"]

TEMPLATE = pathlib.Path(__file__).with_name("report_template.md")


class _Template(string.Template):
    """``${KIND|ARG|...}`` placeholders (keys hold ``|``, ``-``, ``+``, ``,``)
    and no bare ``$name``, so a stray ``$`` in the prose is an error, not a
    silent substitution."""

    braceidpattern = r"[^{}\s]+"
    idpattern = r"(?!)"


def _psr_ready(results, name):
    try:
        f = Facts(results)
        return bool(f.psr_pool(name, "clear") and f.psr_pool(name, "occluded"))
    except KeyError:
        return False


#: Section conditions of the template, ``TOKEN`` or ``TOKEN:ARG``.
NEEDS = {
    "seq": lambda r, a: a in evaluated_sequences(r),
    "group": lambda r, a: bool(evaluated_sequences(r, a)),
    "attr": lambda r, a: bool(evaluated_sequences(r, attribute=a)),
    "tracker": lambda r, a: a in available_trackers(r),
    "row": lambda r, a: a in (r.get("psr_sweep") or {}).get("by_threshold", {}),
    "sweep": lambda r, a: bool(r.get("psr_sweep")),
    "nosweep": lambda r, a: not r.get("psr_sweep"),
    "rtl": lambda r, a: bool(r.get("rtl_check")),
    "reference": lambda r, a: bool(reference_table(r)),
    "psr": _psr_ready,
}


def parse_template(text):
    """``[(name, [tokens], body)]`` of a template's sections (a name ending
    in ``+`` continues the previous section's paragraph or list)."""
    sections = []
    for line in text.splitlines():
        m = re.match(r"^%% section ([\w-]+\+?):(.*)$", line)
        if m:
            sections.append((m.group(1), m.group(2).split(), []))
        elif line.startswith("%%"):
            continue
        elif not sections:
            raise ValueError(f"{TEMPLATE.name}: text before the first section: {line!r}")
        else:
            sections[-1][2].append(line)
    return [(n, toks, "\n".join(body).strip()) for n, toks, body in sections]


def _holds(results, token):
    kind, _, arg = token.partition(":")
    if kind not in NEEDS:
        raise ValueError(f"{TEMPLATE.name}: unknown section condition {token!r}")
    return NEEDS[kind](results, arg)


def render_template(results, blocks, text=None):
    """The template ``text`` (default: :data:`TEMPLATE`) for ``results``.

    Raises
    ------
    KeyError
        A placeholder of a rendered section that the results (or ``blocks``)
        cannot answer; the message names the key.
    """
    text = TEMPLATE.read_text() if text is None else text
    facts = Facts(results, blocks)
    out = []
    for name, tokens, body in parse_template(text):
        if not all(_holds(results, t) for t in tokens):
            continue
        body = _Template(body).substitute(facts)
        if name.endswith("+") and out:
            out[-1] += "\n" + body
        elif body:
            out.append(body)
    return "\n\n".join(out) + "\n"


# -- results.md --------------------------------------------------------------

def render_markdown(results, img_prefix=None):
    """results.md: the tables of a run."""
    run = results.get("run", {})
    parts = ["# Tracker evaluation (OPE)", "",
             f"Run {run.get('date', '?')}, {run.get('wall_s', 0) / 60:.1f} min wall time, "
             f"{run.get('jobs', 1)} job(s). Cells are P@20 / success AUC; bold is the best "
             f"AUC of the row.", "", "## Summary", "", summary_table(results), "",
             "## Per sequence", "", sequence_table(results), "",
             "## Per attribute", "", attribute_table(results), ""]
    if results.get("psr_sweep"):
        parts += ["## PSR gate sweep (`mosse4k-hw`)", "", sweep_table(results), ""]
    if results.get("rtl_check"):
        parts += [f"## RTL check (`{RTL_NAME}` against `{RTL_REFERENCE}`)", "",
                  rtl_table(results), "", rtl_summary(results), "", rtl_cycles_text(results),
                  ""]
    parts += ["## Errors", "", error_list(results), ""]
    return "\n".join(parts)


def write_outputs(results, out):
    """results.json, results.md and the plots into ``out``; returns the
    plot files."""
    out = pathlib.Path(out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "results.json").write_text(json.dumps(results, indent=1) + "\n")
    files = write_plots(results, out)
    (out / "results.md").write_text(render_markdown(results))
    return files


# -- docs/evaluation.md --------------------------------------------------------

def _load_text(run, what="the FPS figures are low"):
    la = run.get("loadavg") or {}
    if la.get("start") is None:
        return ""
    return (f"; load average {la['start']:g} at the start and {la.get('end', 0):g} at the end "
            f"(with {run.get('jobs', 1)} jobs of our own, more means other work shared the "
            f"cores and {what})")


def _run_line(results):
    run = results.get("run", {})
    seqs = results["sequences"]
    syn = [m for m in seqs.values() if m["evaluated"] and m["group"] == "synthetic"]
    sizes = sorted({f"{m['size'][0]}x{m['size'][1]}" for m in syn})
    frames = sorted({m["frames"] for m in syn})
    return (f"Run {run.get('date', '?')}: {len(syn)} synthetic sequences "
            f"({', '.join(sizes) or '–'}, {'/'.join(map(str, frames)) or '–'} frames), "
            f"{len(evaluated_sequences(results, 'real'))} real OTB sequences and "
            f"{len(evaluated_sequences(results, 'real-uw'))} underwater-ized copies; "
            f"{run.get('wall_s', 0) / 60:.1f} min wall time with {run.get('jobs', 1)} "
            f"job(s) on {run.get('cpu_count', '?')} CPU cores (OpenCV {run.get('opencv', '?')}, "
            f"numpy {run.get('numpy', '?')})" + _load_text(run) + ".")


def _resolution_sentence(results):
    scaled = [n for n in available_trackers(results)
              if any(s.get("scale", 1) != 1
                     for s in results["trackers"][n]["sequences"].values())]
    if not scaled:
        return "Every tracker saw the native resolution"
    return f"{', '.join(f'`{n}`' for n in scaled)} ran on downscaled frames"


def _trackers_table(results):
    run = results.get("run", {})
    thr = run.get("psr_threshold", DEFAULT_PSR_THRESHOLD)
    rtl = run.get("rtl_status", "not probed")
    lines = ["| name | family | what |", "|---|---|---|"]
    for n, s in TRACKERS.items():
        extra = ""
        if n in ("mosse4k-hw", "mosse4k-float"):
            extra = f" (PSR threshold {thr:g})"
        if n == RTL_NAME:
            chk = results.get("rtl_check")
            if rtl != "available":
                extra = f" – not run: {rtl}"
            elif chk and any(d.get("evaluated") for d in chk.get("sequences", {}).values()):
                extra = " – run on " + ", ".join(k for k, d in chk["sequences"].items()
                                                  if d.get("evaluated"))
        lines.append(f"| `{n}` | {s.family} | {s.description}{extra} |")
    return "\n".join(lines)


def _real_sentences(results):
    real = evaluated_sequences(results, "real")
    paths = sorted({str(pathlib.Path(results["sequences"][s]["source"]["path"]).parent)
                    for s in real})
    names = (f"`{', '.join(paths)}`: " if paths else "") + (", ".join(real) or "none")
    with_attr = [s for s in real if results["sequences"][s]["attributes"]]
    if not real:
        attr = ""
    elif not with_attr:
        attr = "They carry no `attributes.txt`, so they count in no attribute plot."
    else:
        attr = f"{', '.join(with_attr)} carry attributes (`attributes.txt`)."
    return names, attr


def _plots(img_files, img_dir_rel):
    def img(name, alt):
        return f"![{alt}]({img_dir_rel}/eval_{name})" if name in img_files else ""
    parts = [img("overall.png", "precision and success, all sequences"),
             img("synthetic.png", "synthetic suite"), img("real.png", "real sequences"),
             img("speed.png", "accuracy against speed"), "Per attribute:"]
    parts += [img(f"attr_{a}.png", a.replace("_", " ")) for a in PLOT_ATTRIBUTES
              if f"attr_{a}.png" in img_files]
    return "\n\n".join(p for p in parts if p)


def _findings(results):
    """Machine-written bullets: where mosse4k-hw ranks, per scope."""
    f = Facts(results)
    scopes = [("all", "all sequences")] + [(g, GROUP_TITLES[g]) for g in GROUPS
                                           if evaluated_sequences(results, g)]
    scopes += [(a, a.replace("_", " ")) for a in PLOT_ATTRIBUTES
               if evaluated_sequences(results, attribute=a)]
    return "\n".join(
        f"* {label}: `mosse4k-hw` AUC {f['auc|mosse4k-hw|' + scope]}, P@20 "
        f"{f['p20|mosse4k-hw|' + scope]}, {f['rank|mosse4k-hw|' + scope]}; best "
        f"{f['best|' + scope]}." for scope, label in scopes)


def _rtl_body(results):
    """The RTL check's outcome: the table and the paragraphs chosen from it."""
    chk = results.get("rtl_check")
    if not chk:
        return ""
    if chk.get("status") != "available":
        return rtl_summary(results)
    parts = [rtl_table(results), rtl_summary(results)]
    if chk.get("agree"):
        parts.append("This is agreement on these frames, not a proof that the two agree on "
                     "every input: it shows that on this content, from the PS's "
                     "initialisation on, the Verilog computes what the bit-exact model the "
                     "rest of this page evaluates computes (the system test of `make test`, "
                     "`cocotb_tests/test_system.py`, checks a few 4K frames the same way).")
    parts.append(rtl_cycles_text(results))
    merged = chk.get("merged")
    if merged:
        la = chk.get("loadavg") or {}
        load = (f"; load average {la['start']:g} at the start and {la.get('end', 0):g} at "
                f"the end with {chk.get('jobs', 1)} co-simulation(s) of our own, so a higher "
                f"load means other work shared the cores and the simulation speed is low"
                if la.get("start") is not None else "")
        parts.append(f"The RTL check ran on {merged.get('date', '?')}, after the rest of the "
                     f"evaluation, and was merged into its results (`python -m sim.eval "
                     f"--from-results build/eval/results.json --rtl-merge ...`; "
                     f"{chk.get('wall_s', 0) / 60:.1f} min wall time{load}).")
    return "\n\n".join(p for p in parts if p)


def report_blocks(results, img_files, img_dir_rel="img"):
    """The ready-made text of the template's plain ``${name}`` keys."""
    run = results.get("run", {})
    real_names, real_attr = _real_sentences(results)
    syn = [m for m in results["sequences"].values()
           if m["evaluated"] and m["group"] == "synthetic"]
    return dict(
        run_line=_run_line(results), resolution_sentence=_resolution_sentence(results),
        jobs=str(run.get("jobs", 1)), cv_threads=str(run.get("cv_threads") or "default"),
        hw_rate=(f"{HW_CLOCK_HZ / 1e6:g} MHz / {HW_CYCLES_PER_FRAME:,} cycles per frame = "
                 f"{HW_FPS:.0f} fps"), hw_fps_key=HW_FPS_KEY,
        thr=f"{run.get('psr_threshold', DEFAULT_PSR_THRESHOLD):g}",
        syn_sizes=", ".join(sorted({f"{m['size'][0]}x{m['size'][1]}" for m in syn})) or "–",
        trackers_table=_trackers_table(results), real_names=real_names,
        real_attr_sentence=real_attr, uw_attributes=", ".join(UW_ATTRIBUTES),
        summary_table=summary_table(results), sequence_table=sequence_table(results),
        attribute_table=attribute_table(results), plots=_plots(img_files, img_dir_rel),
        rtl_body=_rtl_body(results), sweep_table=sweep_table(results),
        sweep_changes=sweep_changes(results), reference_table=reference_table(results),
        findings=(_findings(results) if "mosse4k-hw" in available_trackers(results) else ""),
        errors=error_list(results))


def render_docs(results, img_files, img_dir_rel="img"):
    """docs/evaluation.md from a run: the template with the run's figures.

    Raises
    ------
    KeyError
        A figure the template needs is missing from ``results`` (named).
    """
    return render_template(results, report_blocks(results, img_files, img_dir_rel))


def write_docs(results, out, docs_path):
    """Write ``docs_path`` and copy the plots to ``docs/img/eval_*.png``."""
    docs_path = pathlib.Path(docs_path)
    # Render first: a template error must not leave the old images deleted.
    files = sorted(p.name for p in pathlib.Path(out).glob("*.png"))
    text = render_docs(results, files)
    img_dir = docs_path.parent / "img"
    img_dir.mkdir(parents=True, exist_ok=True)
    for old in img_dir.glob("eval_*.png"):
        old.unlink()
    for name in files:
        shutil.copyfile(pathlib.Path(out) / name, img_dir / f"eval_{name}")
    docs_path.write_text(text)
    return docs_path
