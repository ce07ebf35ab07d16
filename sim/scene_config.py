# SPDX-License-Identifier: BSD-2-Clause
"""The configuration of a synthetic underwater scene (:class:`SceneConfig`)
and the attribute names; split from :mod:`sim.scenes`, which re-exports
them."""

import dataclasses
import math
import numbers
from dataclasses import dataclass

import numpy as np

__all__ = ["ATTRIBUTES", "WATER_TYPES", "SceneConfig"]

ATTRIBUTES = ("turbidity", "colour_cast", "low_contrast", "blur", "marine_snow", "caustics",
              "occlusion", "distractors", "camera_shake")

WATER_TYPES = ("green", "blue")


def _is_int(v):
    return isinstance(v, numbers.Integral) and not isinstance(v, bool)


def _is_real(v):
    return isinstance(v, numbers.Real) and not isinstance(v, bool)


@dataclass(frozen=True)
class SceneConfig:
    """Parameters of one synthetic sequence.

    Parameters
    ----------
    name : str
        Sequence name (also the OTB folder name).
    width, height : int
        Frame size in pixels; ``width`` a multiple of 4 (4 pixels a clock).
    frames : int
        Number of frames, >= 1.
    seed : int
        Seed (>= 0) of every random choice of the sequence.
    target_size : int
        Nominal side of the target in pixels, 8..400. The target's box is
        about ``1.1 x 0.65`` times this.
    max_speed : float
        Upper bound (px/frame) of the target centre's speed, camera shake
        excluded.
    attributes : tuple of str
        Subset of :data:`ATTRIBUTES` (stored in canonical order).
    strength : float
        0..2, scales every degradation (0.5 is "easy").
    water : {"green", "blue"}
        Colour of the backscatter and of the colour cast.
    n_distractors : int
        Number of distractors (1..3) when ``"distractors"`` is on.
    render_target : bool
        Draw the target (False gives the same frames without it, for
        analysis; the ground truth is unchanged).

    Raises
    ------
    TypeError, ValueError
        A parameter of the wrong type or out of range; the message names it.
    """
    name: str
    width: int = 3840
    height: int = 2160
    frames: int = 60
    seed: int = 0
    target_size: int = 40
    max_speed: float = 6.0
    attributes: tuple = ()
    strength: float = 1.0
    water: str = "green"
    n_distractors: int = 2
    render_target: bool = True

    def __post_init__(self):
        if not isinstance(self.name, str) or not self.name.strip():
            raise TypeError(f"name must be a non-empty string, got {self.name!r}")
        if any(c in self.name for c in "/\\") or self.name in (".", ".."):
            raise ValueError(f"name {self.name!r} must not contain path separators")
        for key in ("width", "height", "frames", "seed", "target_size", "n_distractors"):
            v = getattr(self, key)
            if not _is_int(v):
                raise TypeError(f"{key} must be an int, got {v!r} ({type(v).__name__})")
        if self.width <= 0 or self.height <= 0:
            raise ValueError(f"frame size {self.width!r}x{self.height!r} must be positive")
        if self.width % 4:
            raise ValueError(f"width {self.width} is not a multiple of 4 (4 pixels a clock)")
        if self.frames < 1:
            raise ValueError(f"frames {self.frames} must be >= 1")
        if self.seed < 0:
            raise ValueError(f"seed {self.seed} must be >= 0")
        if not 8 <= self.target_size <= 400:
            raise ValueError(f"target_size {self.target_size} is out of range 8..400")
        if min(self.width, self.height) < 4 * self.target_size:
            raise ValueError(f"target_size {self.target_size} is too big for the "
                             f"{self.width}x{self.height} frame (needs a side of at least "
                             f"{4 * self.target_size})")
        for key in ("max_speed", "strength"):
            v = getattr(self, key)
            if not _is_real(v) or not math.isfinite(v):
                raise TypeError(f"{key} must be a finite number, got {v!r}")
        if self.max_speed < 0:
            raise ValueError(f"max_speed {self.max_speed} must be >= 0")
        if not 0 <= self.strength <= 2:
            raise ValueError(f"strength {self.strength} is out of range 0..2")
        if self.water not in WATER_TYPES:
            raise ValueError(f"water {self.water!r} is not one of {WATER_TYPES}")
        if not 1 <= self.n_distractors <= 3:
            raise ValueError(f"n_distractors {self.n_distractors} is out of range 1..3")
        if not isinstance(self.render_target, (bool, np.bool_)):
            raise TypeError(f"render_target must be a bool, got {self.render_target!r}")
        attrs = self.attributes
        if isinstance(attrs, str) or not isinstance(attrs, (tuple, list, set, frozenset)):
            raise TypeError(f"attributes must be a tuple of names, got {attrs!r}")
        bad = [a for a in attrs if a not in ATTRIBUTES]
        if bad:
            raise ValueError(f"unknown attributes {bad!r}; known: {', '.join(ATTRIBUTES)}")
        object.__setattr__(self, "attributes", tuple(a for a in ATTRIBUTES if a in attrs))
        # Plain Python types, so configs compare equal and serialise to JSON.
        for key in ("width", "height", "frames", "seed", "target_size", "n_distractors"):
            object.__setattr__(self, key, int(getattr(self, key)))
        for key in ("max_speed", "strength"):
            object.__setattr__(self, key, float(getattr(self, key)))
        object.__setattr__(self, "render_target", bool(self.render_target))

    def as_dict(self):
        """The configuration as a JSON-ready dict."""
        d = dataclasses.asdict(self)
        d["attributes"] = list(self.attributes)
        return d
