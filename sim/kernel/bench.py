# SPDX-License-Identifier: BSD-2-Clause
"""CPU speed of the bit-exact system model, with and without the kernel.

``python -m sim.kernel.bench`` prints the steps per second of
``FixedTracker.step`` on both paths, measured in the same run on the same
frames, and their ratio. The time is CPU time (``time.process_time``) of the
steps alone: the frames are rendered first. Shared machines are noisy; the
ratio of one run is more telling than the absolute figures.
"""

import argparse
import time

__all__ = ["scene_frames", "model_steps_per_s", "compare", "main"]


def scene_frames(steps, sequence=None, width=640, height=360):
    """``steps + 1`` frames of a synthetic sequence and its first box.

    Returns
    -------
    frames : list of (height, width, 3) uint8 arrays
    box : tuple (x, y, w, h) in frame 0
    """
    from sim.scenes import DEFAULT_SEQUENCE, get_scene
    if not isinstance(steps, int) or isinstance(steps, bool) or steps < 1:
        raise ValueError(f"steps={steps!r} must be an int >= 1")
    scene = get_scene(sequence or DEFAULT_SEQUENCE, frames=steps + 1, width=width, height=height)
    return [scene.frame(k) for k in range(steps + 1)], scene.box(0)


def model_steps_per_s(kernel, steps=40, *, frames=None, box=None):
    """CPU steps per second of ``FixedTracker(kernel=kernel).step``.

    Parameters
    ----------
    kernel : bool
        True: the compiled kernel (required); False: the numpy models.
    steps : int
        Steps to time (the tracker is initialised on frame 0, untimed).
    frames, box : optional
        From :func:`scene_frames`; rendered here if not given.

    Returns
    -------
    float
    """
    from sim.model import FixedTracker
    if not isinstance(kernel, bool):
        raise TypeError(f"kernel must be True or False, got {kernel!r}")
    if frames is None:
        frames, box = scene_frames(steps)
    if len(frames) < steps + 1:
        raise ValueError(f"{len(frames)} frames are too few for {steps} steps")
    t = FixedTracker(kernel=kernel).init(frames[0], box)
    spent = 0.0
    for f in frames[1:steps + 1]:
        t0 = time.process_time()
        t.step(f)
        spent += time.process_time() - t0
    return steps / spent


def compare(steps=40, python_steps=None, width=640, height=360, out=print):
    """Both paths on the same frames; prints and returns the figures.

    Parameters
    ----------
    steps : int
        Kernel-path steps.
    python_steps : int or None
        Python-path steps (default ``steps``; it is about ten times slower).
    width, height : int
        Frame size (the step's cost hardly depends on it).
    out : callable or None
        Where the lines go (None: silent).

    Returns
    -------
    dict
        ``kernel`` and ``python`` steps/s, and their ``ratio``.
    """
    n_py = python_steps or steps
    frames, box = scene_frames(max(steps, n_py), width=width, height=height)
    k = model_steps_per_s(True, steps, frames=frames, box=box)
    p = model_steps_per_s(False, n_py, frames=frames, box=box)
    res = {"kernel": k, "python": p, "ratio": k / p}
    if out is not None:
        out(f"bit-exact model, CPU time: kernel {k:.0f} steps/s ({1e3 / k:.2f} ms/step), "
            f"python {p:.0f} steps/s ({1e3 / p:.2f} ms/step), ratio {k / p:.1f}")
    return res


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=100, help="kernel-path steps")
    ap.add_argument("--python-steps", type=int, default=30, help="Python-path steps")
    ap.add_argument("--width", type=int, default=640)
    ap.add_argument("--height", type=int, default=360)
    a = ap.parse_args(argv)
    compare(a.steps, a.python_steps, a.width, a.height)


if __name__ == "__main__":
    main()
