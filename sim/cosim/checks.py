# SPDX-License-Identifier: BSD-2-Clause
"""Checks shared by the two system benches: the cocotb one
(``sim/cosim/system_tb.py``) and the C++ harness's (``sim/cosim/cxx_run.py``).

No cocotb here, so that the C++ harness runs without it.
"""

import numpy as np

from rtl.spec import layout
from rtl.spec.timing import pixel_clock
from rtl.stream.window_model import last_pixel
from rtl.stream.box_model import draw_box, drawn_side
from rtl.spec.regmap import by_name
from sw_ps import regs

__all__ = ["BOX_THICKNESS", "BOX_RGB", "box_for", "h_mismatches", "step_matches",
           "step_record", "tracker_settings", "drawn_position", "drawn_size", "log_drawn",
           "video_error", "position_latency",
           "latency_summary"]

#: Box line thickness the PS sets (pixels).
BOX_THICKNESS = 2
#: The box colour: BOX_COLOUR's reset (the PS leaves it), as (R, G, B).
_C = regs.unpack("BOX_COLOUR", by_name("BOX_COLOUR").reset)
BOX_RGB = (_C["r"], _C["g"], _C["b"])


def box_for(tb, k, init_box):
    """The box ``(x, y, w, h)`` the overlay latched at frame k's start of
    frame: each part from the last result whose interrupt came before the
    frame was handed over.

    ``tb.sent[k]`` is the cycle frame ``k`` was handed over (or its start
    of frame was taken), ``tb.irq_log`` the ``(cycle, part)`` of every
    frame result: its position at its ``position`` interrupt
    (:func:`drawn_position`), its SIZE at its ``frame_done``
    (:func:`drawn_size`).
    """
    t_sof = tb.sent[k]
    box = list(init_box)
    for t, part in tb.irq_log:
        if t < t_sof:
            for i, v in part.items():
                box[i] = v
    return tuple(box)


def position_latency(t_sof, t_irq, pos, k, params, width, height):
    """Clocks from the transfer of the tracking window's last pixel to the
    rise of the position interrupt, as a bench measures it: ``t_sof`` is the
    cycle of the frame's start-of-frame transfer, ``t_irq`` the cycle the
    interrupt was seen high, ``pos`` and ``k`` the position and step the
    frame was captured at (the result before it), in a frame the source
    streams without waiting (:func:`rtl.spec.timing.pixel_clock`). None
    when the bench has no start of frame for it (``t_sof`` None): counted
    as a mismatch by :func:`latency_summary`."""
    if t_sof is None:
        return None
    x, y = last_pixel(*pos, k, params.win_w, params.win_h, width, height)
    return t_irq - (t_sof + pixel_clock(x, y, width, height))


def latency_summary(steps):
    """The fields of a bench's result on the position latency: the frames
    whose LATENCY differs from the bench's own measure (``latency_tb``) and
    the worst measure."""
    return dict(latency_errors=sum(st["latency_tb"] != st["latency"] for st in steps),
                position_latency_clocks=max(st["latency_tb"] or 0 for st in steps))


def step_record(k, res, r):
    """The JSON record of frame ``k``: the RTL's result as the PS read it
    (``res``) beside the model's step (``r``), and whether they match."""
    return dict(frame=k, rtl=[res.cx, res.cy], model=[r.cx, r.cy], decim=res.decim,
                model_decim=r.k, size=list(res.size), model_size=list(r.size), z=res.z,
                model_z=r.z, peak=res.peak, model_peak=r.peak, psr=res.psr, model_psr=r.psr,
                cycles=res.cycles, latency=res.latency, flags=res.flags,
                match=step_matches(res, r))


def tracker_settings(psr_threshold, coast_threshold, scale_step, scale_margin):
    """The settings of an RTL tracker (``CxxTracker``, ``RtlTracker``),
    checked: ``(psr_threshold, coast_threshold, scale_step, scale_margin)``
    as floats and an int, or ``ValueError`` naming the bad one."""
    for name, v in (("psr_threshold", psr_threshold), ("coast_threshold", coast_threshold),
                    ("scale_margin", scale_margin)):
        if not isinstance(v, (int, float)) or isinstance(v, bool) or v < 0:
            raise ValueError(f"{name}={v!r} must be a number >= 0")
    if not isinstance(scale_step, int) or isinstance(scale_step, bool) or not 0 <= scale_step < 256:
        raise ValueError(f"scale_step={scale_step!r} must be an int in 0..255")
    return float(psr_threshold), float(coast_threshold), scale_step, float(scale_margin)


def drawn_position(res):
    """The part of the drawn box (indices into ``(x, y, w, h)``) a frame's
    result (:class:`sw_ps.ops.FrameResult`) sets at its ``position``
    interrupt: an entry of a bench's ``irq_log``."""
    return {0: res.cx, 1: res.cy}


def drawn_size(res):
    """The part set at its ``frame_done`` interrupt: SIZE, as drawn."""
    w, h = map(drawn_side, res.size)
    return {2: w, 3: h}


def log_drawn(irq_log, res, t_pos, t_done):
    """Append a frame's result ``res`` to a bench's ``irq_log`` (read by
    :func:`box_for`): its position at ``t_pos``, the cycle of its
    ``position`` interrupt, and its SIZE at ``t_done``, that of its
    ``frame_done``. A bench sees no new rise of the interrupt line when
    ``frame_done`` is already pending as the position cause is cleared;
    its ``t_done`` is then an older rise, and the SIZE cannot have changed
    before the position, so it is logged at ``t_pos`` at the earliest."""
    irq_log.append((t_pos, drawn_position(res)))
    irq_log.append((max(t_done, t_pos), drawn_size(res)))


def video_error(tb, frames, k, init_box, out):
    """None if output frame ``k + 1`` (``out``, None if it never came) is
    input frame ``k`` with the box latched at its start, else what differs."""
    bx, by, bw, bh = box_for(tb, k + 1, init_box)
    if out is None:
        return f"frame {k}: no output frame"
    want = draw_box(frames[k], bx, by, bw, bh, BOX_THICKNESS, BOX_RGB)
    if np.array_equal(out, want):
        return None
    return (f"frame {k}: output video differs from the input with the box at ({bx}, {by}) in "
            f"{int(np.any(out != want, axis=2).sum())} pixels")


def h_mismatches(got, model, parts):
    """Words of ``parts`` (read back from the RTL) that differ from the model's."""
    want = {layout.PART_A_RE: model.a_re, layout.PART_A_IM: model.a_im, layout.PART_B: model.b,
            layout.PART_H_RE: model.h_re, layout.PART_H_IM: model.h_im}
    return sum(int(x) != int(y) for p in parts for x, y in zip(got[p].flat, want[p].flat))


def step_matches(res, r):
    """A frame's result as the PS read it (:class:`sw_ps.ops.FrameResult`)
    equals the model's step (:class:`sim.model.StepResult`): position, step,
    peak, PSR, coasting, velocity, and the scale search's SIZE and
    SCALE_STATE."""
    return ((res.cx, res.cy, res.decim) == (r.cx, r.cy, r.k) and res.peak == r.peak
            and res.psr == r.psr and res.coasting == r.coasting
            and tuple(res.velocity) == tuple(r.velocity)
            and tuple(res.size) == tuple(r.size) and (res.z, res.n) == (r.z, r.n))
