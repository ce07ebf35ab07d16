# SPDX-License-Identifier: BSD-2-Clause
"""Building blocks of the formal harnesses: past values, the AXI handshake
rules, access to a component's internal state, free inputs.

Amaranth 0.5 has no ``Past``: a past value is a flop in the harness. Every
harness runs in a ``sync`` domain of its own whose reset is tied low: the
flops start at their init values (which are the reset values), so a trace
starts from reset, and the reset behaviour itself is not part of the proofs.
"""

from amaranth import Cat, ClockDomain, Elaboratable, Module, Signal, Value
from amaranth.asserts import AnySeq  # AnyConst/AnySeq are public there in 0.5
from amaranth.hdl import Assert, Assume, Fragment
from amaranth.hdl._ast import SignalSet  # Signals hash by identity only in it

__all__ = ["Harness", "formal_module", "past", "free", "handshake_rules", "internal", "popcount"]


class Harness(Elaboratable):
    """Base of the harnesses: owns the ``sync`` domain, so that its clock can
    be the one port of the emitted design (:func:`rtl.formal.sby.write_job`).

    Attributes
    ----------
    cd : ClockDomain
    """

    def __init__(self):
        self.cd = ClockDomain("sync")

    def elaborate(self, platform):
        raise NotImplementedError


def formal_module(cd):
    """A module with the harness's own ``sync`` domain, reset tied low.

    Parameters
    ----------
    cd : ClockDomain
        :attr:`Harness.cd`.

    Returns
    -------
    (Module, Signal)
        The module and ``past_valid``, high from the second clock on (a past
        value is meaningless in the first one).
    """
    m = Module()
    m.domains += cd
    m.d.comb += cd.rst.eq(0)
    past_valid = Signal()
    m.d.sync += past_valid.eq(1)
    return m, past_valid


def past(m, value, name):
    """``value`` one clock earlier (a flop; its first-clock value is the init value).

    Parameters
    ----------
    m : Module
    value : Value-castable
    name : str
        Name of the flop in the emitted design (counterexample traces show it).
    """
    value = Value.cast(value)
    reg = Signal(len(value), name=name)
    m.d.sync += reg.eq(value)
    return reg


def free(m, *targets):
    """Drive each target from a fresh ``AnySeq``: any value, changing every clock.

    The undriven inputs of a design would otherwise be constants (their init
    value) in the emitted netlist, and the proof would cover one stimulus only.
    """
    for t in targets:
        t = Value.cast(t)
        m.d.comb += t.eq(AnySeq(len(t)))


def handshake_rules(m, past_valid, valid, ready, payload, *, check, name):
    """The VALID/READY rules of AMBA (AXI4-Stream IHI0051 §2.2.1, AXI4 IHI0022
    §A3.2.1) on one channel.

    Once ``valid`` is high it stays high until the clock of ``ready``, and the
    payload does not change while ``valid & ~ready``.

    Parameters
    ----------
    m : Module
    past_valid : Signal
        From :func:`formal_module`.
    valid, ready : Value
    payload : Value-castable or sequence of them
        Everything the source must hold (data, user, last, response, ...).
    check : {Assert, Assume}
        ``Assert`` for a channel the design under proof drives, ``Assume``
        for one the environment drives.
    name : str
        Prefix of the past-value flops.
    """
    if check not in (Assert, Assume):
        raise ValueError(f"check={check!r} must be Assert or Assume")
    if isinstance(payload, (list, tuple)):
        payload = [Value.cast(p) for p in payload]
        payload = Cat(*payload)
    payload = Value.cast(payload)
    v1 = past(m, valid, f"{name}_valid_q")
    r1 = past(m, ready, f"{name}_ready_q")
    p1 = past(m, payload, f"{name}_payload_q")
    with m.If(past_valid & v1 & ~r1):
        m.d.comb += [check(valid, f"{name}: VALID dropped before READY"),
                     check(payload == p1, f"{name}: payload changed while stalled")]


def internal(fragment, name):
    """The signal called ``name`` that a fragment (not its subfragments) assigns.

    A k-induction proof needs invariants on state that no port shows (the
    skid entry, the lanes left in the converter). The harness elaborates the
    component itself, finds the flop here and instantiates the fragment, so
    both refer to the same signal. Fails loudly if the component renamed it.

    Parameters
    ----------
    fragment : Fragment
        ``Fragment.get(component, None)``.
    name : str
    """
    if not isinstance(fragment, Fragment):
        raise TypeError(f"fragment={fragment!r} must be a Fragment")
    found = SignalSet(s for stmts in fragment.statements.values() for st in stmts
                      for s in st._lhs_signals() if s.name == name)
    if len(found) != 1:
        raise LookupError(f"{len(found)} signals named {name!r} are assigned in the fragment; "
                          f"the harness's invariants follow the component's internals")
    return next(iter(found))


def popcount(value):
    """Number of set bits of ``value`` (an expression, width ``len(value).bit_length()``)."""
    value = Value.cast(value)
    total = 0
    for i in range(len(value)):
        total = total + value[i]
    return total
