# SPDX-License-Identifier: BSD-2-Clause
"""Underwater image degradation: the physical effects shared by the synthetic
scenes (``sim/scenes.py``) and the "underwater-ize" transform of real video.

Image formation (Jaffe-McGlamery, simplified as in most underwater
restoration work): each channel ``c`` of the clear scene ``J`` reaches the
camera attenuated by the transmission ``t_c = exp(-beta_c * d)`` over the
range ``d``, plus backscatter (veiling light) ``B_c``::

    I_c = J_c * t_c + B_c * (1 - t_c)

with red absorbed most (``beta_r > beta_g > beta_b``). A colour cast (per
channel gain) and a contrast loss fold into the same per-pixel affine map
``I = J * T + K``, stored as uint8 maps and applied with two OpenCV calls.
Marine snow is drawn as Gaussian flakes; camera motion as a line kernel.

:class:`Underwater` applies these to frames of any size, deterministically
per ``(seed, frame index)``; :class:`UnderwaterSequence` wraps a real
sequence (e.g. :class:`sim.otb.OtbSequence`) and keeps its ground truth.

The functions here are the scene generator's own code (moved, not copied):
``tests/test_scenes.py`` pins the scene bytes, so any edit here that changes
a scene fails there.
"""

import math
import zlib

import cv2
import numpy as np

__all__ = ["BETA", "BACKSCATTER", "CAST_GAIN", "SNOW_COLOUR", "ONE", "LOWRES",
           "UNDERWATER_ATTRIBUTES", "DEFAULT_ATTRIBUTES", "value_noise", "fbm", "line_kernel",
           "depth_map", "colour_maps", "quantise_maps", "apply_colour_maps", "snow_particles",
           "draw_particles", "motion_blur", "Underwater", "UnderwaterSequence"]

#: Attenuation coefficients (1/m) of R, G, B at strength 1: red absorbed most.
BETA = (0.24, 0.10, 0.07)
#: Backscatter (veiling light) colour per water type, RGB 0..255.
BACKSCATTER = {"green": (70, 128, 112), "blue": (45, 100, 140)}
#: Colour-cast gains per water type at strength 1.
CAST_GAIN = {"green": (0.72, 1.04, 0.88), "blue": (0.68, 0.92, 1.1)}
SNOW_COLOUR = (214, 230, 236)
ONE = 128.0     # uint8 code of a gain of 1.0 in the T map
LOWRES = 8      # down-sampling of the smooth maps

#: Effects :class:`Underwater` can apply (names as in ``sim.scenes.ATTRIBUTES``).
UNDERWATER_ATTRIBUTES = ("turbidity", "colour_cast", "low_contrast", "blur", "marine_snow")
#: The default transform: attenuation + backscatter, cast, blur and snow.
DEFAULT_ATTRIBUTES = ("turbidity", "colour_cast", "blur", "marine_snow")

# Stream ids of the transform's generators (static: [seed, _STATIC, id];
# per frame: [seed, k, id]); disjoint like the scene's.
_STATIC = 0x0BA7
_S_HAZE, _S_SNOW, _S_BLUR = 1, 2, 3
_F_SNOW = 101


# ----------------------------------------------------------------------------
# procedural noise
# ----------------------------------------------------------------------------

def value_noise(rng, h, w, cell):
    """Smooth noise in -0.5..0.5 with features of about ``cell`` pixels."""
    gh, gw = h // cell + 3, w // cell + 3
    g = rng.random((gh, gw), dtype=np.float32)
    up = cv2.resize(g, (gw * cell, gh * cell), interpolation=cv2.INTER_CUBIC)
    oy, ox = (int(v) for v in rng.integers(0, cell, 2))
    return up[oy:oy + h, ox:ox + w] - np.float32(0.5)


def fbm(rng, h, w, cells, gain=0.6):
    """Sum of value-noise octaves, amplitude ~ cell**gain, normalised to std 1."""
    acc = np.zeros((h, w), np.float32)
    for c in cells:
        acc += np.float32(c ** gain) * value_noise(rng, h, w, max(1, int(c)))
    acc -= acc.mean()
    acc /= max(float(acc.std()), 1e-6)
    return acc


# ----------------------------------------------------------------------------
# haze, colour cast, contrast
# ----------------------------------------------------------------------------

def depth_map(rng, hl, wl):
    """Range (m) per low-resolution pixel: a seabed receding toward the top
    of the frame (1.5 m at the bottom, about 6 m at the top), with a little
    smooth variation so the haze is not a pure gradient.

    Returns
    -------
    numpy.ndarray
        ``(hl, wl)`` float32 (a read-only broadcast view).
    """
    y = (np.arange(hl, dtype=np.float32)[:, None] + 0.5) / hl
    d = 1.5 + 4.5 * (1 - y) ** 1.3 * (1 + 0.15 * fbm(rng, hl, wl, [max(2, wl // 6)]))
    return np.broadcast_to(d, (hl, wl))


def colour_maps(depth, strength, water="green", turbidity=True, colour_cast=True,
                low_contrast=False, reference=None):
    """The affine map ``I = J*T + K`` of haze, colour cast and contrast loss.

    Parameters
    ----------
    depth : numpy.ndarray
        ``(hl, wl)`` range in metres (:func:`depth_map`).
    strength : float
        Scales every effect (0 = none).
    water : {"green", "blue"}
    turbidity, colour_cast, low_contrast : bool
        Which effects to fold in.
    reference : numpy.ndarray or None
        uint8 RGB image whose degraded mean the contrast loss pulls toward;
        required with ``low_contrast``.

    Returns
    -------
    T, K : numpy.ndarray
        ``(hl, wl, 3)`` float32 gain and offset (K in grey levels).
    """
    hl, wl = depth.shape
    st = strength
    t = np.ones((hl, wl, 3), np.float32)
    back = np.zeros(3, np.float32)
    if turbidity:
        beta = st * np.array(BETA, np.float32)      # red absorbed most
        t = np.exp(-depth[..., None] * beta).astype(np.float32)
        back = np.array(BACKSCATTER[water], np.float32)
    g = np.ones(3, np.float32)
    if colour_cast:
        g0 = np.array(CAST_GAIN[water], np.float32)
        g = np.clip(1 + st * (g0 - 1), 0.05, 1.9)
    c = float(np.clip(1 - 0.4 * st, 0.15, 1)) if low_contrast else 1.0
    T = t * g
    K = back * (1 - t) * g
    if low_contrast:
        if reference is None:
            raise ValueError("low_contrast needs a reference image")
        small = cv2.resize(reference, (wl, hl), interpolation=cv2.INTER_AREA).astype(np.float32)
        m = (small * T + K).reshape(-1, 3).mean(0)
        T, K = T * c, K * c + m * (1 - c)
    return T, K


def quantise_maps(T, K, width, height):
    """uint8 full-resolution maps: ``T`` in units of 1/:data:`ONE`, ``K`` in grey levels."""
    T8 = np.clip(np.round(T * ONE), 0, 255).astype(np.uint8)
    K8 = np.clip(np.round(K), 0, 255).astype(np.uint8)
    return (cv2.resize(T8, (width, height), interpolation=cv2.INTER_LINEAR),
            cv2.resize(K8, (width, height), interpolation=cv2.INTER_LINEAR))


def apply_colour_maps(img, T8, K8):
    """``img = img * T8 / ONE + K8`` in place (uint8, saturating)."""
    cv2.multiply(img, T8, dst=img, scale=1 / ONE)
    cv2.add(img, K8, dst=img)
    return img


# ----------------------------------------------------------------------------
# marine snow
# ----------------------------------------------------------------------------

def snow_particles(rng, m, strength):
    """Motion and look of ``m`` snow flakes (no positions): drift velocity
    (mostly sinking), wobble, size ``sigma`` (px) and opacity."""
    st = strength
    return dict(vel=np.column_stack([rng.normal(0, 0.3, m), rng.uniform(0.2, 1.0, m)]),
                wob_a=rng.uniform(0.5, 2.5, (m, 2)), wob_p=rng.uniform(40, 120, (m, 2)),
                wob_ph=rng.uniform(0, 2 * np.pi, (m, 2)),
                sigma=0.6 + 1.9 * rng.random(m) ** 3,
                alpha=rng.uniform(0.3, 0.85, m) * min(1, 0.4 + st))


def draw_particles(img, pos, sigma, alpha, colour):
    """Blend Gaussian flakes into ``img`` (uint8 RGB, in place).

    Flakes whose footprint leaves the frame are skipped (they are outside
    or entering, and a clipped splat would need per-flake bounds).
    """
    H, W = img.shape[:2]
    sig = sigma
    for lo, hi, r in ((0, 1.0, 2), (1.0, 1.8, 4), (1.8, 9, 6)):
        sel = (sig >= lo) & (sig < hi)
        ix = np.floor(pos[sel, 0]).astype(np.int64)
        iy = np.floor(pos[sel, 1]).astype(np.int64)
        ok = (ix - r >= 0) & (iy - r >= 0) & (ix + r + 1 <= W) & (iy + r + 1 <= H)
        if not ok.any():
            continue
        ix, iy = ix[ok], iy[ok]
        fx = (pos[sel, 0][ok] - ix)[:, None, None]
        fy = (pos[sel, 1][ok] - iy)[:, None, None]
        sg = sig[sel][ok][:, None, None]
        o = np.arange(-r, r + 1)
        wgt = np.exp(-((o[None, None, :] - fx) ** 2 + (o[None, :, None] - fy) ** 2)
                     / (2 * sg * sg)) * alpha[sel][ok][:, None, None]
        yy = iy[:, None, None] + o[None, :, None]
        xx = ix[:, None, None] + o[None, None, :]
        patch = img[yy, xx].astype(np.float32)
        patch += wgt[..., None].astype(np.float32) * (colour - patch)
        img[yy, xx] = (patch + 0.5).astype(np.uint8)
    return img


# ----------------------------------------------------------------------------
# motion blur
# ----------------------------------------------------------------------------

def line_kernel(length, angle):
    """Normalised motion-blur kernel: an anti-aliased line of ``length`` px.

    Returns None for lengths under a pixel (no visible blur).
    """
    if not length > 1.0:
        return None
    r = int(math.ceil(length / 2)) + 1
    k = np.zeros((2 * r + 1, 2 * r + 1), np.float32)
    n = max(2, int(math.ceil(length * 4)))
    s = np.linspace(-length / 2, length / 2, n)
    x = r + s * math.cos(angle)
    y = r + s * math.sin(angle)
    x0, y0 = np.floor(x).astype(int), np.floor(y).astype(int)
    fx, fy = x - x0, y - y0
    # Bilinear splat keeps sub-pixel lengths and angles distinguishable.
    np.add.at(k, (y0, x0), (1 - fx) * (1 - fy))
    np.add.at(k, (y0, x0 + 1), fx * (1 - fy))
    np.add.at(k, (y0 + 1, x0), (1 - fx) * fy)
    np.add.at(k, (y0 + 1, x0 + 1), fx * fy)
    return k / k.sum()


def motion_blur(img, v):
    """Camera motion blur along the image-plane velocity ``v`` (px per
    exposure). Returns a new image, or ``img`` itself below a pixel."""
    ker = line_kernel(float(np.hypot(*v)), math.atan2(v[1], v[0]))
    if ker is None:
        return img
    return cv2.filter2D(img, -1, ker, borderType=cv2.BORDER_REFLECT_101)


# ----------------------------------------------------------------------------
# the transform of real video
# ----------------------------------------------------------------------------

def _rng(seed, *key):
    """The generator of stream ``key`` of ``seed`` (also :mod:`sim.scenes`'s):
    one key, one independent, reproducible stream."""
    return np.random.default_rng([seed, *key])


class Underwater:
    """Make clear-water frames look underwater, deterministically.

    Parameters
    ----------
    width, height : int
        Frame size the transform is built for.
    seed : int
        Seed (>= 0) of every random choice; frame ``k`` of the output
        depends only on ``(seed, k, input frame)``.
    strength : float
        0..2, scales every effect like ``SceneConfig.strength``.
    water : {"green", "blue"}
    attributes : tuple of str
        Subset of :data:`UNDERWATER_ATTRIBUTES`.

    Notes
    -----
    The range map is the scenes' receding seabed (nearer at the bottom of
    the frame): a real sequence has no depth, and a vertical gradient is the
    usual shape of a forward-looking underwater camera's scene. With
    ``low_contrast`` the maps depend on each frame's mean, so they are
    rebuilt per frame.
    """

    def __init__(self, width, height, seed=0, strength=1.0, water="green",
                 attributes=DEFAULT_ATTRIBUTES):
        for key, v in (("width", width), ("height", height), ("seed", seed)):
            if not isinstance(v, (int, np.integer)) or isinstance(v, bool):
                raise TypeError(f"{key} must be an int, got {v!r}")
        if width < 1 or height < 1:
            raise ValueError(f"frame size {width}x{height} must be positive")
        if seed < 0:
            raise ValueError(f"seed {seed} must be >= 0")
        if not isinstance(strength, (int, float)) or isinstance(strength, bool) \
                or not 0 <= strength <= 2:
            raise ValueError(f"strength {strength!r} must be a number in 0..2")
        if water not in BACKSCATTER:
            raise ValueError(f"water {water!r} is not one of {tuple(BACKSCATTER)}")
        if isinstance(attributes, str):
            raise TypeError(f"attributes must be a tuple of names, got {attributes!r}")
        bad = [a for a in attributes if a not in UNDERWATER_ATTRIBUTES]
        if bad:
            raise ValueError(f"unknown attributes {bad}; known: {', '.join(UNDERWATER_ATTRIBUTES)}")
        self.width, self.height, self.seed = int(width), int(height), int(seed)
        self.strength, self.water = float(strength), water
        self.attributes = tuple(a for a in UNDERWATER_ATTRIBUTES if a in attributes)
        on = set(self.attributes)
        st = self.strength
        W, H = self.width, self.height
        self._hl, self._wl = max(2, -(-H // LOWRES)), max(2, -(-W // LOWRES))
        self._colour = st > 0 and bool(on & {"turbidity", "colour_cast", "low_contrast"})
        self._T = self._K = None
        if self._colour:
            self._depth = depth_map(_rng(self.seed, _STATIC, _S_HAZE), self._hl, self._wl)
            if "low_contrast" not in on:
                T, K = colour_maps(self._depth, st, water, "turbidity" in on, "colour_cast" in on)
                self._T, self._K = quantise_maps(T, K, W, H)
        self._snow = None
        if "marine_snow" in on and st > 0:
            rng = _rng(self.seed, _STATIC, _S_SNOW)
            # Same density as the scenes (per megapixel), at least a few flakes.
            count = max(8, int(round(350 * st * W * H / 1e6)))
            self._snow_pad = p = 10.0
            self._snow_dom = np.array([W + 2 * p, H + 2 * p])
            sn = snow_particles(rng, count, st)
            sn["pos0"] = rng.uniform(0, 1, (count, 2)) * self._snow_dom - p
            self._snow = sn
        self._blur = None
        if "blur" in on and st > 0:
            rng = _rng(self.seed, _STATIC, _S_BLUR)
            # Slow vehicle motion: length 0.4..1.0 of (1 + 2*strength) px,
            # heading wandering by ~35 degrees.
            self._blur = dict(len=1.0 + 2.0 * st, head=rng.uniform(0, 2 * np.pi),
                              p_head=rng.uniform(60, 150), p_len=rng.uniform(30, 80),
                              ph=rng.uniform(0, 2 * np.pi))

    def transmission(self):
        """Mean transmission ``t`` of R, G, B over the frame (1 without turbidity)."""
        if not self._colour or "turbidity" not in self.attributes:
            return np.ones(3)
        t = np.exp(-self._depth[..., None] * (self.strength * np.array(BETA)))
        return t.reshape(-1, 3).mean(0)

    def blur_velocity(self, k):
        """Camera blur vector (px) of frame ``k`` (zeros without blur)."""
        b = self._blur
        if b is None:
            return np.zeros(2)
        head = b["head"] + 0.6 * math.sin(2 * np.pi * k / b["p_head"])
        length = b["len"] * (0.7 + 0.3 * math.sin(2 * np.pi * k / b["p_len"] + b["ph"]))
        return length * np.array([math.cos(head), math.sin(head)])

    def apply(self, frame, k):
        """Degraded copy of ``frame`` (uint8 RGB, the built size) as frame ``k``.

        Raises
        ------
        ValueError
            A frame of another size or type.
        """
        if not isinstance(frame, np.ndarray) or frame.dtype != np.uint8 \
                or frame.shape != (self.height, self.width, 3):
            raise ValueError(f"frame must be uint8 ({self.height}, {self.width}, 3), got "
                             f"{getattr(frame, 'dtype', type(frame).__name__)} "
                             f"{getattr(frame, 'shape', '')}")
        k = int(k)
        img = np.ascontiguousarray(frame).copy()
        if self._colour:
            T8, K8 = self._T, self._K
            if T8 is None:          # low contrast: pulled toward this frame's mean
                on = set(self.attributes)
                T, K = colour_maps(self._depth, self.strength, self.water, "turbidity" in on,
                                   "colour_cast" in on, True, reference=frame)
                T8, K8 = quantise_maps(T, K, self.width, self.height)
            apply_colour_maps(img, T8, K8)
        if self._snow is not None:
            sn, t = self._snow, float(k)
            pos = sn["pos0"] + sn["vel"] * t + sn["wob_a"] * np.sin(
                2 * np.pi * t / sn["wob_p"] + sn["wob_ph"])
            p = self._snow_pad
            pos = np.mod(pos + p, self._snow_dom) - p
            alpha = sn["alpha"] * (0.75 + 0.25 * _rng(self.seed, k, _F_SNOW).random(len(pos)))
            draw_particles(img, pos, sn["sigma"], alpha, np.array(SNOW_COLOUR, np.float32))
        if self._blur is not None:
            img = motion_blur(img, self.blur_velocity(k))
        return img


class UnderwaterSequence:
    """A real sequence seen through :class:`Underwater`; ground truth kept.

    Parameters
    ----------
    seq : object
        Anything with ``name``, ``size = (w, h)``, ``attributes``,
        ``__len__``, ``frame(k)``, ``box(k)`` and ``boxes()``
        (:class:`sim.otb.OtbSequence`).
    seed : int or None
        None derives a stable seed from the sequence name (CRC-32), so
        each sequence gets its own snow and haze but repeats run to run.
    strength, water, attributes
        As :class:`Underwater`.
    suffix : str
        Appended to the name (``Car4`` -> ``Car4-uw``).

    Attributes
    ----------
    attributes : tuple of str
        The sequence's own attributes followed by the transform's.
    """

    def __init__(self, seq, seed=None, strength=1.0, water="green",
                 attributes=DEFAULT_ATTRIBUTES, suffix="-uw"):
        self.base = seq
        self.name = f"{seq.name}{suffix}"
        if seed is None:
            seed = zlib.crc32(seq.name.encode()) & 0x7FFFFFFF
        w, h = seq.size
        self.transform = Underwater(w, h, seed, strength, water, attributes)
        self.size = (w, h)
        own = tuple(getattr(seq, "attributes", ()))
        self.attributes = own + tuple(a for a in self.transform.attributes if a not in own)
        self.warnings = [w.replace(f"sequence {seq.name}:", f"sequence {self.name}:", 1)
                         for w in getattr(seq, "warnings", ())]

    def __len__(self):
        return len(self.base)

    def frame(self, k):
        """Degraded RGB uint8 frame ``k``."""
        return self.transform.apply(self.base.frame(k), k)

    def box(self, k):
        return self.base.box(k)

    def boxes(self):
        return self.base.boxes()

    def __iter__(self):
        for k in range(len(self)):
            yield self.frame(k), self.box(k)
