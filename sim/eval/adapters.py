# SPDX-License-Identifier: BSD-2-Clause
"""The common tracker interface: one adapter class per kind of tracker.

The evaluation drives every tracker through :class:`TrackerAdapter`, so
colour order, box conventions and downscaling are handled in one place and
stay out of the tracker's measured time.
"""

import cv2
import numpy as np

__all__ = ["TrackerUnavailable", "convert", "TrackerAdapter", "ModelAdapter", "OpenCvAdapter"]


# ----------------------------------------------------------------------------

class TrackerUnavailable(RuntimeError):
    """A tracker that cannot be built here (a missing module or weights file);
    the message says what is missing."""


def convert(frame_rgb, colour="rgb", scale=1.0):
    """A frame as a tracker takes it: downscaled by ``scale`` per axis
    (INTER_AREA, which averages like a camera's binning) and in ``colour``
    order (``"rgb"`` or ``"bgr"``)."""
    img = frame_rgb
    if scale != 1.0:
        h, w = img.shape[:2]
        img = cv2.resize(img, (max(1, int(round(w * scale))), max(1, int(round(h * scale)))),
                         interpolation=cv2.INTER_AREA)
    if colour == "bgr":
        img = cv2.cvtColor(img, cv2.COLOR_RGB2BGR)
    return img


class TrackerAdapter:
    """One tracker behind one interface.

    ``init(frame_rgb, box)`` and ``update(frame_rgb) -> (ok, box)`` take
    RGB uint8 frames and float ``(x, y, w, h)`` boxes in the frame's
    coordinates. Subclasses implement ``init_native`` / ``update_native`` on
    the frame as the tracker wants it (:meth:`prepare`: colour order,
    scale) and in its box convention; the evaluation calls those directly on
    a per-frame shared copy, so conversions stay out of the tracker's time.

    Parameters
    ----------
    name : str
    scale : float
        Per-axis downscale of the frames the tracker sees (1 = native).
    """

    colour = "rgb"          # channel order of the frames the tracker takes
    integer_boxes = False   # OpenCV trackers take cv::Rect (ints)
    fatal_errors = False    # an update error ends the run (the RTL: no recovery)
    fixed_size = False      # report the initial size centred on the tracked centre
    psr_scale = None        # our trackers: factor of .last.psr to a float PSR

    def __init__(self, name, scale=1.0):
        if not (isinstance(scale, (int, float)) and 0 < scale <= 1):
            raise ValueError(f"{name}: scale {scale!r} must be in (0, 1]")
        self.name = name
        self.scale = float(scale)
        self.sx = self.sy = 1.0
        self.size0 = None
        self.psr = []
        self.gated = 0

    @property
    def input_key(self):
        """The frame form this tracker takes: ``(colour, scale)``."""
        return (self.colour, self.scale)

    def prepare(self, frame_rgb):
        """The frame as this tracker takes it (:func:`convert`)."""
        return convert(frame_rgb, self.colour, self.scale)

    def begin(self, full_shape, native_shape, box):
        """Set the coordinate maps; returns ``box`` in the tracker's frame."""
        self.sx = native_shape[1] / full_shape[1]
        self.sy = native_shape[0] / full_shape[0]
        x, y, w, h = (float(v) for v in box)
        self.size0 = (w, h)
        b = (x * self.sx, y * self.sy, w * self.sx, h * self.sy)
        if self.integer_boxes:
            b = (int(round(b[0])), int(round(b[1])), max(1, int(round(b[2]))),
                 max(1, int(round(b[3]))))
        return b

    def to_frame(self, box):
        """A native box back in full-frame float coordinates."""
        x, y, w, h = (float(v) for v in box)
        if self.fixed_size:
            cx, cy = (x + w / 2) / self.sx, (y + h / 2) / self.sy
            w0, h0 = self.size0
            return (cx - w0 / 2, cy - h0 / 2, w0, h0)
        return (x / self.sx, y / self.sy, w / self.sx, h / self.sy)

    def init(self, frame_rgb, box):
        """Initialise on an RGB frame and a full-frame box; returns self."""
        img = self.prepare(frame_rgb)
        self.init_native(img, self.begin(frame_rgb.shape, img.shape, box))
        return self

    def update(self, frame_rgb):
        """Track one RGB frame: ``(ok, box in full-frame coordinates or None)``."""
        ok, b = self.update_native(self.prepare(frame_rgb))
        return bool(ok), (self.to_frame(b) if ok else None)

    def init_native(self, img, box):
        """Initialise on the prepared frame and the native box."""
        raise NotImplementedError

    def update_native(self, img):
        """Track one prepared frame: ``(ok, native box)``."""
        raise NotImplementedError

    def close(self):
        """Release what the tracker holds (processes, files); idempotent."""

    def extras(self):
        """Tracker-specific figures for results.json."""
        if self.psr_scale is None:
            return {}
        return dict(gated_frames=self.gated,
                    psr=[round(v, 3) for v in self.psr],
                    mean_psr=(float(np.mean(self.psr)) if self.psr else None))


class ModelAdapter(TrackerAdapter):
    """Our trackers (bit-exact model, float reference, RTL): RGB frames,
    float boxes, ``update`` always succeeds; the PSR and the update gate
    are read from ``tracker.last``.

    ``hold`` (what-if, bit-exact model only): on a gated frame the position
    is put back to the previous one, as if the hardware also froze the
    window while the PSR is low.

    With ``raw`` set (the RTL check), every update also records ``steps``:
    per tracked frame the PSR as the tracker gives it (Q16.16 integers for
    the model and the RTL), the update flag and ``.last.cycles``, or None
    for a frame whose update raised.
    """

    def __init__(self, name, tracker, psr_scale=1.0, scale=1.0, hold=False):
        super().__init__(name, scale)
        self.tracker = tracker
        self.psr_scale = psr_scale
        self.hold = hold
        self.raw = False
        self.steps = []

    def init_native(self, img, box):
        self.tracker.init(img, box)

    def close(self):
        close = getattr(self.tracker, "close", None)
        if callable(close):
            close()

    def extras(self):
        d = super().extras()
        if self.raw:
            d["steps"] = self.steps
        return d

    def update_native(self, img):
        prev = getattr(self.tracker, "pos", None)
        if self.raw:
            self.steps.append(None)
        ok, box = self.tracker.update(img)
        last = getattr(self.tracker, "last", None)
        if self.raw and last is not None:
            psr = getattr(last, "psr", None)
            cycles = getattr(last, "cycles", None)
            self.steps[-1] = dict(
                psr=(int(psr) if isinstance(psr, (int, np.integer)) else psr),
                updated=getattr(last, "updated", None),
                cycles=(int(cycles) if cycles is not None else None))
        if last is not None:
            if getattr(last, "psr", None) is not None:
                self.psr.append(float(last.psr) * self.psr_scale)
            if getattr(last, "updated", True) is False:
                self.gated += 1
                if self.hold:
                    self.tracker.pos = prev
                    x, y = prev
                    w, h = self.tracker.size
                    box = (x - w / 2, y - h / 2, w, h)
        return ok, box


class OpenCvAdapter(TrackerAdapter):
    """An OpenCV tracker: BGR frames, integer boxes."""

    colour = "bgr"
    integer_boxes = True

    def __init__(self, name, create, scale=1.0, fixed_size=False):
        super().__init__(name, scale)
        self.create = create
        self.tracker = create()
        self.fixed_size = fixed_size

    def init_native(self, img, box):
        if self.tracker.init(img, tuple(int(v) for v in box)) is False:
            raise RuntimeError(f"{self.name}: init returned False for box {box}")

    def update_native(self, img):
        ok, box = self.tracker.update(img)
        return bool(ok), tuple(float(v) for v in box)
