# SPDX-License-Identifier: BSD-2-Clause
"""The sprites a synthetic scene draws: the fish-like target (and its
distractors) and the occluders; split from :mod:`sim.scenes`."""

import math

import cv2
import numpy as np


def _smoothstep(e0, e1, x):
    """Hermite step from 0 at ``e0`` to 1 at ``e1`` (float32, new array)."""
    t = (x - np.float32(e0)) * np.float32(1 / (e1 - e0))
    np.minimum(t, 1, out=t)
    np.maximum(t, 0, out=t)
    return t * t * (3 - 2 * t)


class _Sprite:
    """A premultiplied RGBA image (float32, 0..255) placed by an affine map.

    ``anchor`` is the sprite point that lands on the requested centre;
    ``points`` (relative to the anchor) outline the shape for boxes.
    """

    def __init__(self, rgba, anchor, points=None):
        self.rgba = np.ascontiguousarray(rgba, np.float32)
        self.alpha = np.ascontiguousarray(self.rgba[..., 3])
        self.anchor = np.asarray(anchor, np.float64)
        self.points = points
        h, w = self.alpha.shape
        self.corners = np.array([[0, 0], [w, 0], [0, h], [w, h]], np.float64) - self.anchor

    @staticmethod
    def matrix(centre, angle, scale):
        """2x3 map from anchor-relative sprite coords to image coords."""
        c, s = math.cos(angle) * scale, math.sin(angle) * scale
        return np.array([[c, -s, centre[0]], [s, c, centre[1]]], np.float64)

    def roi(self, m, pad, shape):
        """Integer image ROI ``(x0, y0, x1, y1)`` covering the placed sprite."""
        pts = self.corners @ m[:, :2].T + m[:, 2]
        x0 = max(int(math.floor(pts[:, 0].min())) - pad, 0)
        y0 = max(int(math.floor(pts[:, 1].min())) - pad, 0)
        x1 = min(int(math.ceil(pts[:, 0].max())) + pad + 1, shape[1])
        y1 = min(int(math.ceil(pts[:, 1].max())) + pad + 1, shape[0])
        return x0, y0, x1, y1

    def warp(self, img, m, roi):
        """``img`` (rgba or alpha) warped into the ROI."""
        x0, y0, x1, y1 = roi
        # Sprite pixel j is centred on sprite coord j; image pixel i spans
        # [i, i+1) (the box convention), so its centre is image coord i + 0.5.
        a = m[:, :2]
        t = m[:, 2] - a @ self.anchor - 0.5 - (x0, y0)
        mm = np.hstack([a, t[:, None]])
        return cv2.warpAffine(img, mm, (x1 - x0, y1 - y0), flags=cv2.INTER_LINEAR,
                              borderMode=cv2.BORDER_CONSTANT, borderValue=0)

    def draw(self, frame, centre, angle, scale, blur=None):
        """Alpha-composite onto ``frame`` (uint8 RGB, in place).

        ``blur`` is a motion-blur kernel applied to the premultiplied sprite,
        which blurs colour and coverage consistently.
        """
        m = self.matrix(centre, angle, scale)
        pad = 2 + (blur.shape[0] // 2 if blur is not None else 0)
        roi = self.roi(m, pad, frame.shape)
        x0, y0, x1, y1 = roi
        if x1 <= x0 or y1 <= y0:
            return
        w = self.warp(self.rgba, m, roi)
        if blur is not None:
            w = cv2.filter2D(w, -1, blur, borderType=cv2.BORDER_CONSTANT)
        a = w[..., 3:4]
        dst = frame[y0:y1, x0:x1]
        out = dst.astype(np.float32) * (1 - a) + w[..., :3]
        np.clip(out + 0.5, 0, 255, out=out)
        dst[...] = out.astype(np.uint8)


def _fish_sprite(rng, size, palette=None, facing=1):
    """A fish-like textured sprite: ellipse body plus tail, stripes and spots.

    Returns the sprite and the palette used (distractors reuse it jittered).
    """
    s = float(size)
    a, b = 0.42 * s, 0.31 * s                     # body semi-axes
    tail_len, tail_h = 0.24 * s, 0.22 * s
    # Shape points in a frame with the body centre at the origin, head at +x.
    phi = np.linspace(0, 2 * np.pi, 72, endpoint=False)
    body = np.stack([a * np.cos(phi), b * np.sin(phi)], 1)
    tail = np.array([[-0.78 * a, 0.0], [-a - tail_len, -tail_h], [-a - 0.7 * tail_len, 0.0],
                     [-a - tail_len, tail_h]])
    pts = np.vstack([body, tail])
    if facing < 0:
        pts[:, 0] = -pts[:, 0]
    lo, hi = pts.min(0), pts.max(0)
    pad = 4
    w = int(math.ceil(hi[0] - lo[0])) + 2 * pad + 1
    h = int(math.ceil(hi[1] - lo[1])) + 2 * pad + 1
    origin = pad - lo                              # sprite coords of the body centre
    # Coverage from a 4x supersampled fill, so the edge is anti-aliased.
    ss = 4
    cov = np.zeros((h * ss, w * ss), np.uint8)
    shift = 4

    def poly(p):
        q = ((p + origin + 0.5) * ss - 0.5) * (1 << shift)
        return np.round(q).astype(np.int32).reshape(-1, 1, 2)

    cv2.fillPoly(cov, [poly(body), poly(tail if facing > 0 else tail * [-1, 1])], 255,
                 lineType=cv2.LINE_8, shift=shift)
    alpha = cv2.resize(cov.astype(np.float32) / 255, (w, h), interpolation=cv2.INTER_AREA)
    alpha = cv2.GaussianBlur(alpha, (0, 0), 0.6)

    if palette is None:
        bases = [(226, 188, 72), (232, 150, 66), (196, 200, 206), (215, 205, 120)]
        base = np.array(bases[int(rng.integers(len(bases)))], np.float32)
        palette = dict(base=base, stripe=float(rng.uniform(0.42, 0.55)),
                       period=float(rng.uniform(0.16, 0.24)), n_spots=int(rng.integers(3, 7)))
    base = palette["base"]
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float32)
    u = (xx - origin[0]) * facing / s              # along the body, head at +
    v = (yy - origin[1]) / s
    # Wavy vertical stripes: the texture a correlation filter locks onto.
    wav = 0.5 + 0.5 * np.sin(2 * np.pi * u / palette["period"] + 2.2 * np.sin(2 * np.pi * v * 1.6)
                             + rng.uniform(0, 2 * np.pi))
    shade = 1 - (1 - palette["stripe"]) * _smoothstep(0.55, 0.75, wav)
    shade *= 1 + 0.25 * np.clip(v / 0.31, -1, 1)   # lighter belly, darker back
    shade = shade * (1 + 0.12 * cv2.resize(rng.standard_normal((h // 3 + 2, w // 3 + 2))
                                           .astype(np.float32), (w, h)))
    for _ in range(palette["n_spots"]):
        cu, cv = rng.uniform(-0.3, 0.3), rng.uniform(-0.18, 0.18)
        rs = rng.uniform(0.035, 0.06)
        shade *= 1 - 0.45 * np.exp(-((u - cu) ** 2 + (v - cv) ** 2) / (2 * rs * rs))
    # Eye: dark pupil in a light ring, a strong local feature near the head.
    d2 = (u - 0.27) ** 2 + (v + 0.05) ** 2
    shade = np.where(d2 < 0.05 ** 2, 0.25, np.where(d2 < 0.075 ** 2, 1.25, shade))
    rgb = np.clip(shade[..., None] * base, 0, 255)
    rgba = np.concatenate([rgb * alpha[..., None], alpha[..., None]], -1)
    anchor = origin + (lo + hi) / 2                # box centre at zero rotation
    return _Sprite(rgba, anchor, pts - (lo + hi) / 2), palette


def _occluder_sprite(rng, half_u, half_w):
    """An opaque kelp-frond-like blob, ``half_u`` x ``half_w`` semi-axes.

    Sprite x is the sweep direction (short axis), y the long axis.
    """
    pad = 4
    w, h = int(2 * half_u) + 2 * pad + 1, int(2 * half_w) + 2 * pad + 1
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float32)
    cx, cy = (w - 1) / 2, (h - 1) / 2
    u, v = (xx - cx) / half_u, (yy - cy) / half_w
    # Boundary wobble along the frond; only outward so the core stays solid.
    wob = 1 + 0.05 * np.abs(np.sin(v * rng.uniform(4, 7) + rng.uniform(0, 6)))
    # Flat-sided along the sweep (a solid core), tapering toward the tips.
    r = (np.abs(u / wob) ** 4 + np.abs(v) ** 2.5) ** 0.25
    alpha = np.clip((1 - r) * min(half_u, half_w) / 1.5 + 0.5, 0, 1).astype(np.float32)
    base = np.array([(112, 98, 44), (95, 105, 52), (120, 112, 96)][int(rng.integers(3))],
                    np.float32)
    veins = 0.85 + 0.15 * np.sin(2 * np.pi * u * rng.uniform(2.5, 4) + 3 * v)
    tex = 1 + 0.18 * cv2.resize(rng.standard_normal((h // 4 + 2, w // 4 + 2)).astype(np.float32),
                                (w, h), interpolation=cv2.INTER_CUBIC)
    rgb = np.clip((veins * tex * (1 - 0.25 * np.abs(u)))[..., None] * base, 0, 255)
    rgba = np.concatenate([rgb * alpha[..., None], alpha[..., None]], -1)
    return _Sprite(rgba, (cx, cy))
