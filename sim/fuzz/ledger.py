# SPDX-License-Identifier: BSD-2-Clause
"""Invariant 1: every command is answered, unless the program cancelled it.

What the design documents (``docs/registers.md`` COMMAND, ``docs/core.md``
"Control plane", ``docs/recovery.md``, ``docs/stream.md`` "Reset"):

* ``capture_patch`` is answered by ``IRQ_STATUS.patch_done``, ``h_from_ps``
  by ``h_done``; sent while busy they wait (STATUS.busy), none is dropped;
* ``start_at_init`` has no interrupt: it is answered when the core has
  loaded INIT_POS, i.e. when STATUS.busy (which covers a pending
  ``start_at_init``) reads 0 after it; a position outside the frame is then
  clamped with ``FLAGS.pos_clamped``;
* ``CONTROL.operate`` is a standing command: while it is set, frames of known
  size are tracked and each result raises ``frame_done`` (``overrun`` flags a
  skipped frame, it answers nothing);
* ``COMMAND.soft_reset`` resets the core, pending commands included: a
  command pending at a soft reset, or sent in the same write (the core is in
  reset in that clock), is cancelled; CONTROL is the register file's and
  stays, so tracking resumes;
* ``aresetn`` cancels everything and clears CONTROL.

Flags never answer a command: the design keeps every command pending until
it can be carried out. A command still pending when the drain (clean video,
no new commands) has run its bound is a **hang**.
"""

from dataclasses import dataclass

__all__ = ["Cmd", "Ledger", "ANSWER", "KINDS"]

#: The interrupt cause that answers each command kind (start_at_init: STATUS.busy low).
ANSWER = {"capture_patch": "patch_done", "h_from_ps": "h_done", "track": "frame_done",
          "start_at_init": None}
KINDS = tuple(ANSWER)
#: Clocks within which an answer observed after a cancel may still belong
#: to the cancelled command (it happened during the cancelling write).
_CANCEL_SLACK = 64


@dataclass
class Cmd:
    """One command: ``kind`` (:data:`KINDS`) sent at clock ``t``.

    ``explicit`` is False for the re-armed expectation of ``track`` after
    each result or soft reset (not counted as a command issued). ``state``
    is ``pending``, ``answered``, ``cancelled`` or ``hang``.
    """
    kind: str
    t: int
    explicit: bool = True
    state: str = "pending"
    t_done: int = None
    why: str = ""


class Ledger:
    """The commands of one program and their answers."""

    def __init__(self):
        self.cmds = []
        self.operate = False
        self.operate_seen = False     # operate was set since the last core reset
        self.cancelled_at = {}        # kind -> clock of the last cancel
        self.unexpected = []          # (clock, cause) answers no command asked for
        # answers still owed to commands one answer covered: a command sent
        # after the first one's processing began is a pending bit of its
        # own, and answered again (the ledger cannot see when it began)
        self.spare = {}

    # -- bookkeeping
    def _issue(self, kind, t, explicit=True, state="pending", why=""):
        c = Cmd(kind, t, explicit, state, t if state != "pending" else None, why)
        self.cmds.append(c)
        return c

    def pending(self, kind=None, before=None):
        """Pending commands (of ``kind``, sent before clock ``before``)."""
        return [c for c in self.cmds if c.state == "pending" and (kind is None or c.kind == kind)
                and (before is None or c.t < before)]

    def _cancel(self, t, why, kinds=KINDS):
        for k in kinds:
            self.spare[k] = 0
        for c in self.pending():
            if c.kind in kinds:
                c.state, c.t_done, c.why = "cancelled", t, why
                self.cancelled_at[c.kind] = t

    # -- what the PS did
    def command(self, t, bits):
        """A COMMAND write with the strobe ``bits`` (dict) taking effect at clock ``t``."""
        soft = bits.get("soft_reset", 0)
        if soft:
            self._cancel(t, "soft reset")
            self.operate_seen = self.operate
        for kind in ("capture_patch", "h_from_ps", "start_at_init"):
            if bits.get(kind):
                if soft:
                    self._issue(kind, t, state="cancelled", why="same write as soft_reset")
                    self.cancelled_at[kind] = t
                else:
                    self._issue(kind, t)
        if soft and self.operate:
            self._issue("track", t, explicit=False)

    def control(self, t, operate):
        """CONTROL read back after a write: ``operate`` at clock ``t``."""
        if operate and not self.operate:
            self._issue("track", t)
            self.operate_seen = True
        elif not operate and self.operate:
            self._cancel(t, "operate cleared", ("track",))
        self.operate = bool(operate)

    def arm_track(self, t):
        """Expect a ``frame_done`` after clock ``t`` if tracking is on (the drain)."""
        if self.operate:
            self._issue("track", t, explicit=False)

    def hard_reset(self, t):
        self._cancel(t, "aresetn")
        self.operate = self.operate_seen = False

    # -- what the PL answered
    def event(self, t, cause):
        """Interrupt ``cause`` newly seen at clock ``t``."""
        kind = {v: k for k, v in ANSWER.items() if v}.get(cause)
        if kind is None:
            return
        hit = self.pending(kind, before=t)
        for c in hit:
            c.state, c.t_done = "answered", t
        if hit:
            # never more answers than commands (since the last cancel)
            self.spare[kind] = self.spare.get(kind, 0) + len(hit) - 1
        elif self.spare.get(kind, 0) > 0:
            self.spare[kind] -= 1
        else:
            recent = t - self.cancelled_at.get(kind, -10 ** 12) <= _CANCEL_SLACK
            late_track = kind == "track" and self.operate_seen
            if not (recent or late_track):
                self.unexpected.append((t, cause))
        if kind == "track" and self.operate:
            self._issue("track", t, explicit=False)

    def busy_low(self, t):
        """STATUS read at clock ``t`` (its start) with busy low: answers
        every start_at_init sent before; returns those."""
        hit = self.pending("start_at_init", before=t)
        for c in hit:
            c.state, c.t_done = "answered", t
        return hit

    def close(self, t, before):
        """End of the drain: commands sent before clock ``before`` and still
        pending are hangs; later re-armed expectations are dropped."""
        hangs = []
        for c in self.pending():
            if c.t <= before:
                c.state, c.t_done, c.why = "hang", t, "no answer within the drain's bound"
                hangs.append(c)
            else:
                self.cmds.remove(c)
        return hangs

    # -- figures
    def figures(self):
        ex = [c for c in self.cmds if c.explicit]
        count = lambda s: sum(c.state == s for c in ex)
        return dict(issued=len(ex), answered=count("answered"), cancelled=count("cancelled"),
                    hangs=sum(c.state == "hang" for c in self.cmds),
                    unexpected=len(self.unexpected))
