# SPDX-License-Identifier: BSD-2-Clause
"""Control-plane fuzzing of the whole emitted design (``mosse_tracker``) on
the C++ Verilator harness (:mod:`sim.cosim.cxx_sim`).

* :mod:`sim.fuzz.program`: the programs, random (seeded) or directed: PS
  register writes, commands, BRAM accesses, soft and hard resets, sink
  back-pressure, at random times against a video of random (sometimes
  broken) frames of changing sizes;
* :mod:`sim.fuzz.video`: the frames as beats, and the front end's framing
  as the checker needs it (which beats may carry the box);
* :mod:`sim.fuzz.ledger`: the commands and their answers (hangs), the
  coordinates (wraps);
* :mod:`sim.fuzz.video_check`: the output video against the input plus one
  box at a position the tracker had;
* :mod:`sim.fuzz.runner`: one program on the harness, observed: its ops,
  the interrupt handler, the polls, the drain;
* :mod:`sim.fuzz.clean`: the clean re-initialisation against
  :class:`sim.model.FixedTracker`;
* :mod:`sim.fuzz.session`: a program from start to verdict
  (:func:`~sim.fuzz.session.run_program`), the coordinate checks;
* :mod:`sim.fuzz.directed`: the control-plane defects of issue 12 as programs;
* ``python -m sim.fuzz``: many programs, the figures (``make fuzz``).

``docs/fuzz.md`` says what is fuzzed, the invariants and how to replay a seed.
"""

from .program import Program, generate

__all__ = ["Program", "generate"]
