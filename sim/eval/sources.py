# SPDX-License-Identifier: BSD-2-Clause
"""Sequence sources: the synthetic suite, OTB folders and their
underwater-ized copies behind one picklable :class:`SourceSpec`, and the
resolution of the RTL check's ``NAME[:N]`` items."""

import dataclasses
import pathlib
import re
import zlib
from dataclasses import dataclass

from ..otb import OtbSequence, SequenceError
from ..scenes import ATTRIBUTES, SUITE, Scene, SceneConfig, easy_suite
from ..underwater import DEFAULT_ATTRIBUTES as UW_ATTRIBUTES
from ..underwater import UnderwaterSequence
from .protocol import DEFAULT_RTL_FRAMES, OTB_ATTRIBUTE_ALIASES

__all__ = ["SourceSpec", "parse_rtl_item", "resolve_rtl_sequences", "spec_from_meta",
           "synthetic_names", "synthetic_config"]


class _SceneSequence:
    """A :class:`sim.scenes.Scene` with the sequence interface of OtbSequence
    (its first ``max_frames`` frames when given: the same frames as the
    whole sequence's, unlike a config with fewer frames)."""

    def __init__(self, config, max_frames=None):
        self.scene = Scene(config)
        self.name = config.name
        self.size = (config.width, config.height)
        self.attributes = tuple(config.attributes)
        self.n = len(self.scene) if not max_frames else min(len(self.scene), max_frames)

    def __len__(self):
        return self.n

    def frame(self, k):
        if not 0 <= k < self.n:
            raise IndexError(f"frame index {k} is out of range for {self.n} frames")
        return self.scene.frame(k)

    def box(self, k):
        return self.scene.box(k)

    def boxes(self):
        return self.scene.boxes()[:self.n]

    def occlusion_fractions(self):
        """Hidden fraction of the target per frame (for the PSR analysis)."""
        return [round(self.scene.occlusion(k), 4) for k in range(len(self))]


def _canonical_attributes(attrs):
    """OTB attribute codes as the scene names, without repeats."""
    out = []
    for a in attrs:
        c = OTB_ATTRIBUTE_ALIASES.get(a.lower(), a.lower() if a.lower() in ATTRIBUTES else a)
        if c not in out:
            out.append(c)
    return tuple(out)


@dataclass(frozen=True)
class SourceSpec:
    """Where a sequence comes from (picklable; opened in the worker).

    Parameters
    ----------
    name : str
        The sequence name in results.json.
    kind : {"synthetic", "otb", "otb-uw"}
    config : SceneConfig or None
        For ``synthetic``.
    path : str or None
        The OTB folder for ``otb`` and ``otb-uw``.
    max_frames : int or None
        Only the first N frames (an RTL check sequence; a synthetic one is
        cut from the whole sequence, so its frames are the same).
    uw_strength, uw_water, uw_seed
        The underwater-ize transform of ``otb-uw`` (seed None: from the name).
    big : bool
        A synthetic sequence of the big-target group (``synthetic-big``).
    """
    name: str
    kind: str
    config: SceneConfig = None
    path: str = None
    max_frames: int = None
    uw_strength: float = 1.0
    uw_water: str = "green"
    uw_seed: int = None
    big: bool = False

    @property
    def group(self):
        """The results group: ``synthetic`` (``synthetic-big``), ``real`` or ``real-uw``."""
        if self.kind == "synthetic" and self.big:
            return "synthetic-big"
        return {"synthetic": "synthetic", "otb": "real", "otb-uw": "real-uw"}[self.kind]

    def describe(self):
        """The ``source`` entry of results.json (enough to open it again)."""
        if self.kind == "synthetic":
            c = self.config
            d = dict(kind=self.kind, scene=c.as_dict())
            if self.big:
                d["big"] = True
            if self.max_frames:
                d["max_frames"] = self.max_frames
            return d
        d = dict(kind=self.kind, path=str(self.path), max_frames=self.max_frames)
        if self.kind == "otb-uw":
            d.update(underwater=dict(strength=self.uw_strength, water=self.uw_water,
                                     seed=self.seed(), attributes=list(UW_ATTRIBUTES)))
        return d

    def expected_frames(self):
        """Frame count for the progress bar (a guess for unreadable folders)."""
        if self.kind == "synthetic":
            n = self.config.frames
            return min(n, self.max_frames) if self.max_frames else n
        img = pathlib.Path(self.path) / "img"
        try:
            n = sum(1 for p in img.iterdir() if p.suffix.lower() in (".jpg", ".jpeg", ".png"))
        except OSError:
            return 0
        return min(n, self.max_frames) if self.max_frames else n

    def open(self):
        """The sequence object (``name``, ``size``, ``attributes``, ``len``,
        ``frame(k)`` RGB uint8, ``box(k)``, ``boxes()``).

        Raises
        ------
        SequenceError
            A missing or malformed OTB folder; the message names it.
        """
        if self.kind == "synthetic":
            seq = _SceneSequence(self.config, self.max_frames)
            seq.name = self.name
            return seq
        base = pathlib.Path(self.path).name
        try:
            seq = OtbSequence(self.path, max_frames=self.max_frames)
        except SequenceError as e:
            # Name the sequence as results.json does (Car4-uw, Car4#2).
            raise SequenceError(str(e).replace(f"sequence {base}:", f"sequence {self.name}:",
                                               1)) from None
        seq.name = self.name        # frame errors name it too
        seq.attributes = _canonical_attributes(seq.attributes)
        if self.kind == "otb-uw":
            seq = UnderwaterSequence(seq, seed=self.seed(), strength=self.uw_strength,
                                     water=self.uw_water)
        seq.name = self.name
        return seq

    def seed(self):
        """Seed of the underwater-ize transform: ``uw_seed`` or the CRC-32 of
        the folder name (each sequence its own snow, the same every run)."""
        if self.uw_seed is not None:
            return self.uw_seed
        return zlib.crc32(pathlib.Path(self.path).name.encode()) & 0x7FFFFFFF


# NAME, NAME[:N] or NAME:N
_RTL_ITEM = re.compile(r"^(?P<name>.+?)(?:\[:(?P<a>\d+)\]|:(?P<b>\d+))?$")


def parse_rtl_item(text, default_frames=DEFAULT_RTL_FRAMES):
    """``"Car4[:40]"`` or ``"Car4:40"`` -> ``("Car4", 40)``; ``"Car4"`` ->
    ``("Car4", default_frames)``.

    Raises
    ------
    ValueError
        An empty name or fewer than 2 frames.
    """
    m = _RTL_ITEM.match(text.strip())
    if not m or not m.group("name").strip():
        raise ValueError(f"--rtl-sequences {text!r}: expected NAME or NAME[:N]")
    n = int(m.group("a") or m.group("b") or default_frames)
    if n < 2:
        raise ValueError(f"--rtl-sequences {text!r}: need at least 2 frames (one to "
                         f"initialise, one to track)")
    return m.group("name").strip(), n


def spec_from_meta(name, meta):
    """The SourceSpec of an evaluated sequence of a saved results.json."""
    src = meta.get("source") or {}
    kind = src.get("kind")
    if kind == "synthetic":
        cfg = SceneConfig(**src["scene"])
        return SourceSpec(name, "synthetic", config=cfg, max_frames=src.get("max_frames"),
                          big=bool(src.get("big")))
    if kind == "otb":
        return SourceSpec(name, "otb", path=src["path"], max_frames=src.get("max_frames"))
    if kind == "otb-uw":
        uw = src.get("underwater") or {}
        return SourceSpec(name, "otb-uw", path=src["path"], max_frames=src.get("max_frames"),
                          uw_strength=uw.get("strength", 1.0), uw_water=uw.get("water", "green"),
                          uw_seed=uw.get("seed"))
    return None


def resolve_rtl_sequences(items, specs=(), otb_paths=(), default_frames=DEFAULT_RTL_FRAMES,
                          width=None, height=None, seed_offset=0):
    """The RTL check sequences: ``(specs, errors)``.

    Each item (``NAME[:N]``) names a sequence of the run (``specs``: the
    same source, cut to its first N frames), else an OTB folder among
    ``otb_paths`` (``NAME-uw``: its underwater-ized copy), else a synthetic
    suite sequence (at ``width`` x ``height``). ``errors`` are ``(item,
    reason)`` pairs of the items that name none of these.
    """
    by_name = {s.name: s for s in specs}
    otb = {pathlib.Path(p).name: pathlib.Path(p) for p in otb_paths}
    out, errors, seen = [], [], set()
    for item in items:
        base, n = parse_rtl_item(item, default_frames)
        name = f"{base}[:{n}]"
        if name in seen:
            continue
        seen.add(name)
        spec = by_name.get(base)
        if spec is None and base in otb:
            spec = SourceSpec(base, "otb", path=str(otb[base]))
        elif spec is None and base.endswith("-uw") and base[:-3] in otb:
            spec = SourceSpec(base, "otb-uw", path=str(otb[base[:-3]]))
        elif spec is None and base in synthetic_names():
            cfg = synthetic_config(base, None, width, height, seed_offset)
            spec = SourceSpec(base, "synthetic", config=cfg)
        if spec is None:
            errors.append((name, f"RTL check: no sequence {base!r} (not among the run's "
                                 f"sequences, --sequences or the synthetic suite)"))
            continue
        cap = min(n, spec.max_frames) if spec.max_frames else n
        out.append(dataclasses.replace(spec, name=name, max_frames=cap))
    return out, errors


def synthetic_names():
    """Names ``--synthetic`` accepts: the suite, then the easy suite."""
    return list(SUITE) + [c.name for c in easy_suite()]


def synthetic_config(name, frames=None, width=None, height=None, seed_offset=0):
    """The config of a suite (or easy-suite) sequence with overrides.

    Raises
    ------
    ValueError
        Unknown name or an invalid override (the message names it).
    """
    easy = {c.name: c for c in easy_suite()}
    if name in SUITE:
        cfg = SUITE[name]
    elif name in easy:
        cfg = easy[name]
    else:
        raise ValueError(f"unknown synthetic sequence {name!r}; known: "
                         f"{', '.join(synthetic_names())}")
    over = {k: v for k, v in (("frames", frames), ("width", width), ("height", height))
            if v is not None}
    if seed_offset:
        over["seed"] = cfg.seed + seed_offset
    return dataclasses.replace(cfg, **over)


