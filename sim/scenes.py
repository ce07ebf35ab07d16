# SPDX-License-Identifier: BSD-2-Clause
"""Deterministic synthetic underwater video with ground truth.

A :class:`Scene` renders a textured fish-like target swimming over a seabed,
degraded by the effects an underwater-tracking survey lists: turbidity (haze
with red absorbed most), colour cast, low contrast, motion blur, marine snow,
flickering caustics, occlusion, similar-looking distractors and camera shake.
Each effect is switched on by its name in :data:`ATTRIBUTES` and scaled by
``strength``.

Frame ``k`` depends only on ``(config, k)``: static layers (background,
haze maps, sensor-noise tile, trajectories) are computed once per scene from
seeded generators, per-frame randomness comes from
``np.random.default_rng([seed, k, stream])``. Frames can therefore be
rendered in any order, from several threads, and repeat bit for bit.

Pipeline of one frame (all full-frame work in uint8 OpenCV ops)::

    seabed crop at the shake offset
    -> distractors, target, occluders (alpha-composited on small ROIs)
    -> caustic light (low-res pattern, upsampled, multiplicative)
    -> haze + colour cast + low contrast (one per-pixel affine map, I*T + K)
    -> marine snow -> camera motion blur -> sensor noise

``python -m sim.scenes --out DIR`` writes the suite in OTB layout.
"""

import argparse
import dataclasses
import json
import math
import pathlib
from dataclasses import dataclass

import cv2
import numpy as np

from .scene_config import ATTRIBUTES, SceneConfig, _is_int
from .scene_sprites import _fish_sprite, _occluder_sprite, _smoothstep
from .underwater import (LOWRES, ONE, SNOW_COLOUR, apply_colour_maps, colour_maps, depth_map,
                         draw_particles, motion_blur, quantise_maps, snow_particles)
# One seeded generator per key: the definition the underwater-ize transform uses.
from .underwater import _rng
from .underwater import fbm as _fbm
from .underwater import line_kernel as _line_kernel

__all__ = ["ATTRIBUTES", "SceneConfig", "Scene", "SUITE", "DEFAULT_SEQUENCE", "get_scene",
           "easy_suite", "write_otb", "main"]

# Stream ids of the seeded generators. Static streams use keys
# [seed, _STATIC, id], per-frame ones [seed, k, id]; the id ranges are
# disjoint, so no static key can equal a per-frame one.
_STATIC = 0x5CE1
_S_BG, _S_HAZE, _S_NOISE, _S_PATH, _S_TARGET, _S_SHAKE, _S_DISTR, _S_OCC, _S_SNOW, \
    _S_CAUSTIC, _S_BLUR = range(1, 12)
_F_NOISE, _F_SNOW, _F_CAUSTIC = 101, 102, 103

_MARGIN = 100          # px the target keeps from the frame border (less on small frames)
_SHAKE_PAD = 16        # px of extra seabed around the frame; bounds the shake
_NOISE_TILE = 256      # period of the sensor-noise tile
_NOISE_SIGMA = 2.0     # grey levels
_LOWRES = LOWRES       # down-sampling of the smooth layers (haze maps, caustics)
_ONE = ONE             # uint8 code of a gain of 1.0 in the T and caustic maps
_REF_FRAMES = 150      # trajectory length the motion is designed over


# ----------------------------------------------------------------------------
# small helpers
# ----------------------------------------------------------------------------

def _check_index(k, n):
    if not _is_int(k):
        raise TypeError(f"frame index must be an int, got {k!r} ({type(k).__name__})")
    k = int(k)
    if not -n <= k < n:
        raise IndexError(f"frame index {k} is out of range for {n} frames")
    return k % n


# ----------------------------------------------------------------------------
# the scene
# ----------------------------------------------------------------------------

class Scene:
    """A rendered synthetic sequence.

    Parameters
    ----------
    config : SceneConfig

    Attributes
    ----------
    config : SceneConfig
    attributes : tuple of str
        The enabled attributes, in :data:`ATTRIBUTES` order.

    Notes
    -----
    Construction precomputes the static layers (seabed, haze maps, noise
    tile, all trajectories and ground truth); :meth:`frame` only reads them,
    so it is safe to call from several threads.
    """

    def __init__(self, config):
        if not isinstance(config, SceneConfig):
            raise TypeError(f"config must be a SceneConfig, got {type(config).__name__}")
        # Re-run the checks: a config may have been built with object.__setattr__.
        config = dataclasses.replace(config)
        self.config = config
        self.attributes = config.attributes
        on = set(config.attributes)
        self._on = on
        st = float(config.strength)
        self._st = st
        W, H, n = config.width, config.height, config.frames
        self._W, self._H, self._n = W, H, n
        # Trajectories are drawn for at least _REF_FRAMES frames and cut, so a
        # shorter sequence's motion (not its event timing) is a prefix of the
        # full one's.
        self._n_ref = max(n, _REF_FRAMES)

        self._build_shake(on, st)
        self._build_target()
        self._build_background()
        self._build_colour_maps(on, st)
        self._build_noise()
        self._distractors = self._build_distractors() if "distractors" in on else []
        self._occluders = self._build_occluders() if "occlusion" in on else []
        if "marine_snow" in on:
            self._build_snow()
        if "caustics" in on:
            self._build_caustics()
        if "blur" in on:
            self._build_blur()

    # -- static layers ---------------------------------------------------

    def _build_shake(self, on, st):
        n = self._n_ref
        self._shake_ref = np.zeros((n, 2), np.int64)
        self._shake = self._shake_ref[:self._n]
        if "camera_shake" not in on or st == 0:
            return
        rng = _rng(self.config.seed, _STATIC, _S_SHAKE)
        # Mean-reverting random walk: jitter of a few px that does not drift
        # off, plus occasional jolts.
        lim = min(_SHAKE_PAD - 2, 6 * st + 1)
        off = np.zeros(2)
        out = np.zeros((n, 2))
        for k in range(n):
            step = rng.normal(0, 1.0 * st, 2)
            if rng.random() < 0.05:
                step += rng.normal(0, 2.5 * st, 2)
            off = np.clip(0.85 * off + step, -lim, lim)
            out[k] = off
        self._shake_ref = np.round(out).astype(np.int64)
        self._shake = self._shake_ref[:self._n]

    def _build_target(self):
        cfg = self.config
        n, W, H, s = self._n_ref, self._W, self._H, cfg.target_size
        rng = _rng(cfg.seed, _STATIC, _S_PATH)
        t = np.arange(n, dtype=np.float64)
        # Swimming direction decides which way the fish faces, once.
        drift_dir = rng.uniform(0, 2 * np.pi)
        facing = 1 if math.cos(drift_dir) >= 0 else -1
        self._target, self._palette = _fish_sprite(_rng(cfg.seed, _STATIC, _S_TARGET), s,
                                                   facing=facing)
        # Rotation (a few degrees) and scale (a few percent) jitter, slow.
        self._angle = np.deg2rad(rng.uniform(-4, 4) + 3.5 * np.sin(
            2 * np.pi * t / rng.uniform(50, 120) + rng.uniform(0, 2 * np.pi)))
        self._scale = 1 + 0.04 * np.sin(2 * np.pi * t / rng.uniform(60, 140)
                                        + rng.uniform(0, 2 * np.pi))
        rel = self._rel_boxes(self._target, self._angle, self._scale)   # x0, y0, x1, y1
        # The path is the box centre; the anchor follows it minus the box
        # centre's small offset under rotation, so the speed bound is exact.
        rel_c = (rel[:, :2] + rel[:, 2:]) / 2
        rel = rel - np.hstack([rel_c, rel_c])
        # Path: slow drift plus a few low-frequency sinusoids per axis.
        path = np.outer(t, [math.cos(drift_dir), 0.5 * math.sin(drift_dir)]) \
            * rng.uniform(0.2, 0.4)
        for _ in range(3):
            for ax, amp in ((0, 1.0), (1, 0.6)):
                period = rng.uniform(35, 140)
                path[:, ax] += amp * rng.uniform(0.3, 1.0) * period / (2 * np.pi) * np.sin(
                    2 * np.pi * t / period + rng.uniform(0, 2 * np.pi))
        path -= path[0]
        if n > 1:
            peak = np.linalg.norm(np.diff(path, axis=0), axis=1).max()
            if peak > 0:
                path *= cfg.max_speed * rng.uniform(0.6, 0.85) / peak
        # Keep the whole box at least the margin (plus shake) from the border.
        ext = np.maximum(-rel[:, :2].min(0), rel[:, 2:].max(0))
        margin = min(_MARGIN, (min(W, H) - 2 * ext.max()) / 3)
        shake = self._shake_ref
        lo = margin + np.abs(shake).max(initial=0) + np.array([-rel[:, 0].min(),
                                                               -rel[:, 1].min()])
        hi = np.array([W, H]) - margin - np.abs(shake).max(initial=0) \
            - np.array([rel[:, 2].max(), rel[:, 3].max()])
        avail = np.maximum(hi - lo, 0)
        span = np.ptp(path, axis=0)
        path *= np.minimum(1, avail / np.maximum(span, 1e-9))
        span = np.ptp(path, axis=0)
        path += lo - path.min(0) + rng.uniform(0, 1, 2) * (avail - span)
        self._path_ref = path
        m = self._n
        self._path, self._angle, self._scale = path[:m], self._angle[:m], self._scale[:m]
        self._anchor = self._path - rel_c[:m]                 # scene coords of the sprite anchor
        b = rel[:m] + np.hstack([self._path, self._path]) + np.hstack([self._shake, self._shake])
        self._boxes = np.column_stack([b[:, 0], b[:, 1], b[:, 2] - b[:, 0], b[:, 3] - b[:, 1]])
        self._target_centre = self._anchor + self._shake     # image coords of the anchor

    @staticmethod
    def _rel_boxes(sprite, angle, scale):
        """Anchor-relative (x0, y0, x1, y1) of the placed shape, per frame."""
        c, s = np.cos(angle)[:, None] * scale[:, None], np.sin(angle)[:, None] * scale[:, None]
        p = sprite.points
        x = c * p[:, 0] - s * p[:, 1]
        y = s * p[:, 0] + c * p[:, 1]
        return np.column_stack([x.min(1), y.min(1), x.max(1), y.max(1)])

    def _build_background(self):
        cfg = self.config
        H, W, p = self._H, self._W, _SHAKE_PAD
        h, w = H + 2 * p, W + 2 * p
        rng = _rng(cfg.seed, _STATIC, _S_BG)
        s = cfg.target_size
        # Synthesised at half resolution (4x less float work), then upsampled:
        # the finest octave is still ~4 px at full resolution.
        f = 2
        hh, wh = -(-h // f), -(-w // f)
        detail = _fbm(rng, hh, wh, [max(1, c // f) for c in (4, 8, 16, 32, 64, 128, 256)],
                      gain=0.35)
        large = _fbm(rng, hh, wh, [c // f for c in (200, 400, 800)], gain=0.8)
        rock = _smoothstep(0.2, 0.7, cv2.scaleAdd(detail, 0.35, large))
        # Sand ripples, bent by the large-scale noise so they are not periodic.
        ang = rng.uniform(0, np.pi)
        kr = np.float32(2 * np.pi * f / (rng.uniform(1.2, 2.0) * s))
        phase = (np.arange(hh, dtype=np.float32)[:, None] * (kr * np.float32(math.sin(ang)))
                 + np.arange(wh, dtype=np.float32)[None, :] * (kr * np.float32(math.cos(ang))))
        ripple = np.sin(cv2.scaleAdd(large, 2.5, phase))
        sand = np.array([200, 182, 142]) * rng.uniform(0.9, 1.05, 3)
        stone = np.array([118, 110, 98]) * rng.uniform(0.85, 1.1, 3)
        # Luminance of each material, weighted by its coverage.
        lum_sand = cv2.addWeighted(detail, 0.16, ripple, 0.07, 1.0)
        crev = _smoothstep(0.5, 1.8, -detail)                     # dark crevices in rock
        lum_rock = cv2.addWeighted(detail, 0.3, crev, -0.25, 1.0)
        wa = cv2.multiply(lum_sand, 1 - rock)
        wb = cv2.multiply(lum_rock, rock)
        half = cv2.merge([cv2.addWeighted(wa, float(sand[c]), wb, float(stone[c]), 0.0,
                                          dtype=cv2.CV_8U) for c in range(3)])
        self._bg = cv2.resize(half, (wh * f, hh * f), interpolation=cv2.INTER_CUBIC)[:h, :w]

    def _build_colour_maps(self, on, st):
        """Per-pixel affine map ``I = J*T + K`` of haze, colour cast and contrast."""
        cfg = self.config
        H, W = self._H, self._W
        hl, wl = max(2, -(-H // _LOWRES)), max(2, -(-W // _LOWRES))
        turb, cast, lowc = ("turbidity" in on, "colour_cast" in on, "low_contrast" in on)
        self._T = self._K = None
        if st == 0 or not (turb or cast or lowc):
            return
        rng = _rng(cfg.seed, _STATIC, _S_HAZE)
        # Shared with the underwater-ize transform of real video (sim/underwater.py).
        d = depth_map(rng, hl, wl)
        T, K = colour_maps(d, st, cfg.water, turb, cast, lowc, reference=self._bg)
        self._T, self._K = quantise_maps(T, K, W, H)

    def _build_noise(self):
        rng = _rng(self.config.seed, _STATIC, _S_NOISE)
        tile = np.clip(np.round(128 + _NOISE_SIGMA * rng.standard_normal(
            (_NOISE_TILE, _NOISE_TILE, 3))), 0, 255).astype(np.uint8)
        reps = (-(-(self._H + _NOISE_TILE) // _NOISE_TILE), -(-(self._W + _NOISE_TILE)
                                                              // _NOISE_TILE), 1)
        self._noise = np.tile(tile, reps)[:self._H + _NOISE_TILE, :self._W + _NOISE_TILE]

    def _build_distractors(self):
        cfg = self.config
        rng = _rng(cfg.seed, _STATIC, _S_DISTR)
        n, s = self._n, cfg.target_size
        t = np.arange(n, dtype=np.float64)
        out = []
        nd = cfg.n_distractors
        h_t = float(np.median(self._boxes[:, 3]))
        for i in range(nd):
            pal = dict(self._palette)
            pal["base"] = np.clip(pal["base"] * rng.uniform(0.9, 1.1, 3), 0, 255).astype(np.float32)
            pal["period"] *= rng.uniform(0.85, 1.15)
            facing = 1 if rng.random() < 0.5 else -1
            size = max(8, int(round(s * rng.uniform(0.88, 1.1))))
            spr, _ = _fish_sprite(_rng(cfg.seed, _STATIC, _S_DISTR, 10 + i), size, pal, facing)
            # Cross the target's path at frame kc, passing within ~1 box height.
            kc = min(n - 1, int(round((n - 1) * (0.2 + 0.6 * (i + 0.5) / nd
                                                + rng.uniform(-0.05, 0.05)))))
            speed = max(1.5, cfg.max_speed * rng.uniform(0.5, 1.0))
            # Fish swim head first: heading within ~35 degrees of facing.
            heading = (0 if facing > 0 else np.pi) + rng.uniform(-0.6, 0.6)
            vel = speed * np.array([math.cos(heading), math.sin(heading)])
            normal = np.array([-vel[1], vel[0]]) / speed
            miss = rng.choice([-1, 1]) * rng.uniform(0.5, 1.1) * h_t
            wig_p = rng.uniform(40, 100)
            wiggle = 6 * np.sin(2 * np.pi * (t - kc) / wig_p)
            centre = self._path[kc] + normal * miss + np.outer(t - kc, vel) \
                + np.outer(wiggle, normal)
            ang = np.deg2rad(rng.uniform(-5, 5) + 3 * np.sin(2 * np.pi * t / rng.uniform(40, 90)))
            out.append(dict(sprite=spr, centre=centre, angle=ang, scale=np.ones(n), kc=kc))
        return out

    def _occluder_pose(self, occ, k):
        rel = (k - occ["kc"]) * occ["v"] * occ["u"] + occ["w0"] * occ["nrm"]
        return self._path[k] + rel, occ["angle"] + occ["sway"][k]

    def _build_occluders(self):
        """Two kelp fronds sweeping over the target: one partial, one full pass.

        The relative motion is a constant velocity past the target, so the
        hidden fraction ramps up, holds for a few frames and ramps down.
        """
        cfg = self.config
        rng = _rng(cfg.seed, _STATIC, _S_OCC)
        n = self._n
        rel = self._rel_boxes(self._target, self._angle, self._scale)
        ext = float(np.max(np.abs(rel)))                 # target half-extent, any direction
        ramp = max(2, round(n / 40))                     # frames to cover the target
        hold = max(2, round(n / 25))                     # frames fully covered
        v = 2 * ext / ramp
        out = []
        for i, (frac, full) in enumerate(((0.3, False), (0.68, True))):
            kc = int(round((n - 1) * frac))
            ang = rng.uniform(-0.35, 0.35) + (np.pi if rng.random() < 0.5 else 0)
            u = np.array([math.cos(ang), math.sin(ang)])
            half_u = ext + hold * v / 2 + 3
            half_w = 5.0 * ext
            t = np.arange(n)
            sway = np.deg2rad(3 * np.sin(2 * np.pi * t / rng.uniform(40, 80)))
            occ = dict(kc=kc, v=v, u=u, nrm=np.array([-u[1], u[0]]), w0=0.0, angle=ang,
                       sway=sway, frac=frac)
            orng = _rng(cfg.seed, _STATIC, _S_OCC, 10 + i)
            if full:
                # Grow the frond until the target is hidden for `hold` frames.
                for _ in range(20):
                    occ["sprite"] = _occluder_sprite(orng, half_u, half_w)
                    ks = range(max(0, kc - ramp - hold), min(n, kc + ramp + hold + 1))
                    if sum(self._hidden(k, [occ]) >= 0.99 for k in ks) >= min(hold, n):
                        break
                    half_u += v / 2
                    orng = _rng(cfg.seed, _STATIC, _S_OCC, 10 + i)
            else:
                # Pass off-centre so that about half of the target is hidden.
                occ["sprite"] = _occluder_sprite(orng, half_u, half_w)
                side = 1 if rng.random() < 0.5 else -1
                lo_w, hi_w = 0.0, half_w + ext
                for _ in range(25):
                    occ["w0"] = side * (lo_w + hi_w) / 2
                    f = self._hidden(kc, [occ])
                    if abs(f - 0.5) < 0.03:
                        break
                    lo_w, hi_w = (occ["w0"] * side, hi_w) if f > 0.5 else (lo_w, occ["w0"] * side)
            out.append(occ)
        return out

    def _hidden(self, k, occluders):
        """Fraction of the target's coverage behind the occluders in frame k."""
        if not occluders:
            return 0.0
        tgt = self._target
        # Shake moves everything alike, so scene coordinates suffice; the
        # window is the target's own footprint (scene coords may be < 0).
        m = tgt.matrix(self._anchor[k], self._angle[k], self._scale[k])
        pts = tgt.corners @ m[:, :2].T + m[:, 2]
        ox, oy = math.floor(pts[:, 0].min()) - 2, math.floor(pts[:, 1].min()) - 2
        wx, wy = math.ceil(pts[:, 0].max()) + 3 - ox, math.ceil(pts[:, 1].max()) + 3 - oy
        r = (0, 0, wx, wy)
        mt = m.copy()
        mt[:, 2] -= (ox, oy)
        a_t = tgt.warp(tgt.alpha, mt, r)
        clear = np.ones_like(a_t)
        for occ in occluders:
            c, ang = self._occluder_pose(occ, k)
            mo = occ["sprite"].matrix(c - (ox, oy), ang, 1.0)
            clear *= 1 - occ["sprite"].warp(occ["sprite"].alpha, mo, r)
        tot = float(a_t.sum())
        return 0.0 if tot <= 0 else float(np.clip(1 - (a_t * clear).sum() / tot, 0, 1))

    def _build_snow(self):
        cfg = self.config
        st = self._st
        W, H, n = self._W, self._H, self._n_ref
        p = 40.0
        self._snow_dom = np.array([W + 2 * p, H + 2 * p])
        self._snow_pad = p

        # Free particles fill the frame and wrap around its (padded) domain.
        rng = _rng(cfg.seed, _STATIC, _S_SNOW)
        count = int(round(350 * st * W * H / 1e6))
        free = snow_particles(rng, count, st)
        free["pos0"] = rng.uniform(0, 1, (count, 2)) * self._snow_dom - p
        # Near-target particles: one beside the target's path every few
        # frames, then drifting like the rest, so a few are always close by.
        rng = _rng(cfg.seed, _STATIC, _S_SNOW, 1)
        n_near = int(math.ceil(n / 8 * min(1.0, st + 0.25))) if st > 0 else 0
        kk = np.linspace(0, n - 1, n_near)
        near = snow_particles(rng, n_near, st)
        near["pos0"] = self._path_ref[np.round(kk).astype(int)] \
            + rng.uniform(-1.5, 1.5, (n_near, 2)) * cfg.target_size - near["vel"] * kk[:, None]
        self._snow = {key: np.concatenate([free[key], near[key]]) for key in free}
        self._snow["wrap"] = np.r_[np.ones(count, bool), np.zeros(n_near, bool)]
        self._snow["colour"] = np.array(SNOW_COLOUR, np.float32)

    def _build_caustics(self):
        cfg = self.config
        rng = _rng(cfg.seed, _STATIC, _S_CAUSTIC)
        s = self._st
        hl, wl = max(2, -(-self._H // _LOWRES)), max(2, -(-self._W // _LOWRES))
        ys = ((np.arange(hl, dtype=np.float32) + 0.5) * self._H / hl)[:, None]
        xs = ((np.arange(wl, dtype=np.float32) + 0.5) * self._W / wl)[None, :]
        waves = []
        for _ in range(2):
            field = []
            for _ in range(3):
                a = rng.uniform(0, np.pi)
                kk = 2 * np.pi / rng.uniform(180, 360)
                field.append((kk * math.cos(a), kk * math.sin(a), rng.uniform(0.08, 0.2)
                              * rng.choice([-1, 1]), rng.uniform(0, 2 * np.pi)))
            waves.append(field)
        warp = [(2 * np.pi / rng.uniform(300, 600), rng.uniform(0.03, 0.08), rng.uniform(0, 6),
                 rng.uniform(30, 60)) for _ in range(2)]
        self._caustic = dict(xs=xs, ys=ys, waves=waves, warp=warp, amp=0.35 * s,
                             tint=np.array([0.75, 1.0, 0.95], np.float32), flick=0.12 * s,
                             flick_p=rng.uniform(20, 45), flick_ph=rng.uniform(0, 2 * np.pi),
                             shape=(hl, wl))

    def _build_blur(self):
        rng = _rng(self.config.seed, _STATIC, _S_BLUR)
        n = self._n
        t = np.arange(n)
        # The vehicle's own slow motion blurs the whole frame even without shake.
        head = rng.uniform(0, 2 * np.pi) + 0.6 * np.sin(2 * np.pi * t / rng.uniform(60, 150))
        base = (2.0 + 3.0 * self._st) * np.column_stack([np.cos(head), np.sin(head)]) \
            * (0.7 + 0.3 * np.sin(2 * np.pi * t / rng.uniform(30, 80)))[:, None]
        dsh = np.vstack([np.zeros((1, 2)), np.diff(self._shake, axis=0)])
        self._cam_blur = base + dsh
        # Exposure as a fraction of the frame time: blur length per px/frame.
        self._exposure = 0.6 * self._st

    # -- per frame -------------------------------------------------------

    def _caustic_map(self, k, dx, dy):
        c = self._caustic
        x, y = c["xs"] - dx, c["ys"] - dy       # scene coordinates of the light on the seabed
        t = float(k)
        (kw0, a0, p0, s0), (kw1, a1, p1, s1) = c["warp"]
        xw = x + s0 * np.sin(y * kw0 + t * a0 + p0)
        yw = y + s1 * np.sin(x * kw1 + t * a1 + p1)
        light = 0
        for field in c["waves"]:
            acc = 0
            for kx, ky, om, ph in field:
                acc = acc + np.sin(xw * kx + yw * ky + t * om + ph)
            # Ridges where the wave sum crosses zero: the bright caustic network.
            light = light + np.clip(1 - np.abs(acc) / 1.2, 0, 1) ** 6
        light = light - 0.22
        rng = _rng(self.config.seed, k, _F_CAUSTIC)
        g = 1 + c["flick"] * (0.65 * math.sin(2 * np.pi * k / c["flick_p"] + c["flick_ph"])
                              + 0.35 * rng.uniform(-1, 1))
        lm = g * (1 + c["amp"] * light[..., None] * c["tint"])
        lm8 = np.clip(np.round(lm * _ONE), 0, 255).astype(np.uint8)
        return cv2.resize(lm8, (self._W, self._H), interpolation=cv2.INTER_LINEAR)

    def _draw_snow(self, img, k, dx, dy):
        sn = self._snow
        t = float(k)
        pos = sn["pos0"] + sn["vel"] * t + sn["wob_a"] * np.sin(2 * np.pi * t / sn["wob_p"]
                                                                 + sn["wob_ph"])
        p = self._snow_pad
        wrapped = np.mod(pos + p, self._snow_dom) - p
        pos = np.where(sn["wrap"][:, None], wrapped, pos) + (dx, dy)
        rng = _rng(self.config.seed, k, _F_SNOW)
        alpha = sn["alpha"] * (0.75 + 0.25 * rng.random(len(pos)))     # twinkle
        draw_particles(img, pos, sn["sigma"], alpha, sn["colour"])

    def _sprite_blur(self, vel):
        if "blur" not in self._on:
            return None
        v = np.asarray(vel, np.float64) * self._exposure
        return _line_kernel(float(np.hypot(*v)), math.atan2(v[1], v[0]))

    @staticmethod
    def _velocity(track, k):
        n = len(track)
        if n < 2:
            return np.zeros(2)
        a, b = (k - 1, k) if k > 0 else (0, 1)
        return track[b] - track[a]

    def frame(self, k):
        """Frame ``k`` as a ``(height, width, 3)`` uint8 RGB array (a new array).

        Raises
        ------
        IndexError
            ``k`` outside ``-len(self)..len(self)-1``.
        """
        k = _check_index(k, self._n)
        H, W, p = self._H, self._W, _SHAKE_PAD
        dx, dy = (int(v) for v in self._shake[k])
        img = self._bg[p - dy:p - dy + H, p - dx:p - dx + W].copy()
        sh = np.array([dx, dy], np.float64)
        for d in self._distractors:
            d["sprite"].draw(img, d["centre"][k] + sh, d["angle"][k], 1.0,
                             self._sprite_blur(self._velocity(d["centre"], k)))
        if self.config.render_target:
            self._target.draw(img, self._target_centre[k], self._angle[k], self._scale[k],
                              self._sprite_blur(self._velocity(self._path, k)))
        for occ in self._occluders:
            c, ang = self._occluder_pose(occ, k)
            vel = self._velocity(self._path, k) + occ["v"] * occ["u"]
            occ["sprite"].draw(img, c + sh, ang, 1.0, self._sprite_blur(vel))
        if "caustics" in self._on:
            img = cv2.multiply(img, self._caustic_map(k, dx, dy), scale=1 / _ONE)
        if self._T is not None:
            apply_colour_maps(img, self._T, self._K)
        if "marine_snow" in self._on:
            self._draw_snow(img, k, dx, dy)
        if "blur" in self._on:
            img = motion_blur(img, self._cam_blur[k])
        oy, ox = (int(v) for v in _rng(self.config.seed, k, _F_NOISE).integers(0, _NOISE_TILE, 2))
        cv2.addWeighted(img, 1.0, self._noise[oy:oy + H, ox:ox + W], 1.0, -128.0, dst=img)
        return img

    # -- ground truth and analysis ------------------------------------------

    def __len__(self):
        return self._n

    def box(self, k):
        """Ground-truth ``(x, y, w, h)`` of frame ``k`` (OTB convention, 0-based).

        The box is the target's full visible extent (shape outline, camera
        shake included), also while it is occluded.
        """
        k = _check_index(k, self._n)
        return tuple(float(v) for v in self._boxes[k])

    def boxes(self):
        """All ground-truth boxes, ``(frames, 4)`` float64 (a copy)."""
        return self._boxes.copy()

    def centre(self, k):
        """Centre ``(x + w/2, y + h/2)`` of the ground-truth box of frame ``k``."""
        x, y, w, h = self.box(k)
        return (x + w / 2, y + h / 2)

    def occlusion(self, k):
        """Fraction (0..1) of the target hidden by occluders in frame ``k``."""
        k = _check_index(k, self._n)
        return self._hidden(k, self._occluders)

    def shake(self, k):
        """Camera-shake offset ``(dx, dy)`` (integer px) of frame ``k``."""
        k = _check_index(k, self._n)
        return tuple(int(v) for v in self._shake[k])

    def distractor_centres(self):
        """Image-coordinate centres of the distractors, ``(n, frames, 2)``.

        Empty (``n = 0``) without the ``"distractors"`` attribute.
        """
        if not self._distractors:
            return np.zeros((0, self._n, 2))
        return np.stack([d["centre"] + self._shake for d in self._distractors])

    def __iter__(self):
        """Yield ``(frame, box)`` for every frame in order."""
        for k in range(self._n):
            yield self.frame(k), self.box(k)

    def __repr__(self):
        c = self.config
        return (f"Scene({c.name!r}, {c.width}x{c.height}, {c.frames} frames, "
                f"attributes={list(c.attributes)}, strength={c.strength})")


# ----------------------------------------------------------------------------
# the suite
# ----------------------------------------------------------------------------

def _suite():
    seqs = [
        # Default: moderate haze and cast, snow, caustics; no occlusion, no
        # distractors, slow enough for a 64x64 window.
        SceneConfig("reef_haze", seed=1, max_speed=4.0, strength=1.0,
                    attributes=("turbidity", "colour_cast", "marine_snow", "caustics")),
        SceneConfig("kelp_occlusion", seed=2, max_speed=4.0,
                    attributes=("occlusion", "turbidity", "marine_snow")),
        SceneConfig("school_distractors", seed=3, max_speed=4.5, n_distractors=3,
                    attributes=("distractors", "colour_cast", "caustics")),
        SceneConfig("murky_lowcontrast", seed=4, max_speed=3.5, strength=1.3,
                    attributes=("turbidity", "low_contrast", "marine_snow")),
        SceneConfig("shaky_cam", seed=5, max_speed=4.0,
                    attributes=("camera_shake", "blur", "turbidity")),
        SceneConfig("caustic_flicker", seed=6, max_speed=4.0, strength=1.5,
                    attributes=("caustics", "colour_cast", "low_contrast")),
        SceneConfig("snowstorm", seed=7, max_speed=4.0, strength=2.0,
                    attributes=("marine_snow", "turbidity")),
        SceneConfig("blur_chase", seed=8, max_speed=6.0, strength=1.2,
                    attributes=("blur", "camera_shake", "colour_cast")),
        SceneConfig("green_cast", seed=9, max_speed=4.0, strength=1.4, water="green",
                    attributes=("colour_cast", "turbidity", "low_contrast")),
        SceneConfig("deep_blue", seed=10, max_speed=4.0, strength=1.6, water="blue",
                    attributes=("colour_cast", "turbidity", "low_contrast", "marine_snow")),
        SceneConfig("rock_pass", seed=11, max_speed=4.0, water="blue",
                    attributes=("occlusion", "camera_shake", "caustics")),
        SceneConfig("wreck_school", seed=12, max_speed=4.0, n_distractors=2,
                    attributes=("distractors", "turbidity", "occlusion", "low_contrast")),
        SceneConfig("mixed_hard", seed=13, max_speed=5.0, strength=1.5, n_distractors=2,
                    attributes=ATTRIBUTES),
        SceneConfig("mixed_easy", seed=14, max_speed=3.0, strength=0.5, n_distractors=1,
                    attributes=("turbidity", "colour_cast", "marine_snow", "caustics",
                                "camera_shake", "distractors")),
    ]
    return {c.name: dataclasses.replace(c, frames=150) for c in seqs}


SUITE = _suite()
DEFAULT_SEQUENCE = "reef_haze"


def get_scene(name, **overrides):
    """The suite's sequence ``name``, with config fields replaced by ``overrides``.

    Raises
    ------
    ValueError
        Unknown sequence name or override key (the message names it).
    """
    if name not in SUITE:
        raise ValueError(f"unknown sequence {name!r}; known: {', '.join(SUITE)}")
    fields = {f.name for f in dataclasses.fields(SceneConfig)}
    bad = sorted(set(overrides) - fields)
    if bad:
        raise ValueError(f"unknown SceneConfig field(s) {bad}; known: {', '.join(sorted(fields))}")
    return Scene(dataclasses.replace(SUITE[name], **overrides))


def easy_suite(width=640, height=360, frames=60):
    """Easy sequences (strength 0.5, a few mild attributes) for fast tests.

    Returns
    -------
    list of SceneConfig
    """
    common = dict(width=width, height=height, frames=frames, strength=0.5, max_speed=3.0)
    return [
        SceneConfig("easy_haze", seed=101, attributes=("turbidity", "colour_cast"), **common),
        SceneConfig("easy_snow", seed=102, attributes=("marine_snow", "turbidity"), **common),
        SceneConfig("easy_caustics", seed=103, attributes=("caustics", "low_contrast"),
                    **common),
        SceneConfig("easy_shake", seed=104, attributes=("camera_shake", "blur"), **common),
        SceneConfig("easy_blue", seed=105, water="blue",
                    attributes=("colour_cast", "turbidity", "marine_snow"), **common),
    ]


# ----------------------------------------------------------------------------
# output
# ----------------------------------------------------------------------------

def write_otb(scene, root, jpeg_quality=95, progress=None):
    """Write a scene in OTB layout.

    Writes ``root/<name>/img/0001.jpg...``, ``groundtruth_rect.txt``
    (``x,y,w,h`` with 2 decimals, 0-based), ``attributes.txt`` (one a line),
    ``occlusion.txt`` (hidden fraction a line) and ``meta.json`` (the config).

    Parameters
    ----------
    scene : Scene
    root : path
    jpeg_quality : int
        0..100.
    progress : callable or None
        Called with 1 after each frame (e.g. ``tqdm.update``).

    Returns
    -------
    pathlib.Path
        The sequence folder.
    """
    if not isinstance(scene, Scene):
        raise TypeError(f"scene must be a Scene, got {type(scene).__name__}")
    if not _is_int(jpeg_quality) or not 0 <= jpeg_quality <= 100:
        raise ValueError(f"jpeg_quality {jpeg_quality!r} must be an int in 0..100")
    folder = pathlib.Path(root) / scene.config.name
    img_dir = folder / "img"
    img_dir.mkdir(parents=True, exist_ok=True)
    digits = max(4, len(str(len(scene))))
    params = [cv2.IMWRITE_JPEG_QUALITY, int(jpeg_quality)]
    for k in range(len(scene)):
        path = img_dir / f"{k + 1:0{digits}d}.jpg"
        if not cv2.imwrite(str(path), cv2.cvtColor(scene.frame(k), cv2.COLOR_RGB2BGR), params):
            raise OSError(f"cv2.imwrite failed for {path}")
        if progress is not None:
            progress(1)
    lines = [",".join(f"{v:.2f}" for v in b) for b in scene.boxes()]
    (folder / "groundtruth_rect.txt").write_text("\n".join(lines) + "\n")
    (folder / "attributes.txt").write_text("".join(a + "\n" for a in scene.attributes))
    (folder / "occlusion.txt").write_text(
        "".join(f"{scene.occlusion(k):.4f}\n" for k in range(len(scene))))
    (folder / "meta.json").write_text(json.dumps(scene.config.as_dict(), indent=2) + "\n")
    return folder


def main(argv=None):
    """Command line: write the suite (or named sequences) in OTB layout."""
    from tqdm import tqdm
    ap = argparse.ArgumentParser(description="Write the synthetic underwater suite "
                                             "in OTB layout.")
    ap.add_argument("--out", required=True, help="output folder")
    ap.add_argument("--names", nargs="+", default=None,
                    help=f"sequences (default: all of {', '.join(SUITE)})")
    ap.add_argument("--frames", type=int, default=None)
    ap.add_argument("--width", type=int, default=None)
    ap.add_argument("--height", type=int, default=None)
    ap.add_argument("--jpeg-quality", type=int, default=95)
    a = ap.parse_args(argv)
    names = a.names or list(SUITE)
    over = {k: v for k, v in (("frames", a.frames), ("width", a.width), ("height", a.height))
            if v is not None}
    try:
        configs = [dataclasses.replace(SUITE[nm], **over) if nm in SUITE else nm
                   for nm in names]
    except (TypeError, ValueError) as e:
        ap.error(str(e))
    unknown = [c for c in configs if isinstance(c, str)]
    if unknown:
        ap.error(f"unknown sequence(s) {unknown}; known: {', '.join(SUITE)}")
    out = []
    with tqdm(total=sum(c.frames for c in configs), unit="frame") as bar:
        for c in configs:
            bar.set_description(c.name)
            out.append(write_otb(Scene(c), a.out, a.jpeg_quality, progress=bar.update))
    for f in out:
        print(f)
    return out


if __name__ == "__main__":
    main()
