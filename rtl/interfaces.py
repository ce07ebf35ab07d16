# SPDX-License-Identifier: BSD-2-Clause
"""The bus interfaces between the tracker's components, declared once.

Each is a :class:`wiring.Signature` seen from the side that drives the
request (the controller, master or source): the memory, slave or sink takes
it ``In(...)``, i.e. flipped. Components connect them with
:func:`wiring.connect`; only the top level (``rtl/top.py``) turns them into
the flat port names Vivado's IP packager infers its interfaces from
(``bram_coef_addr``, ``s_axi_ctrl_awaddr``, ``s_axis_video_tdata``, ...),
with :func:`flat_members` and :func:`connect_flat`.
"""

from amaranth.lib import wiring
from amaranth.lib.wiring import In, Out

__all__ = ["BramPortSignature", "VideoStreamSignature", "AxiLiteSignature", "flat_members",
           "connect_flat"]


def _check_width(name, v, lo, hi):
    if not isinstance(v, int) or isinstance(v, bool):
        raise TypeError(f"{name}={v!r} must be an int")
    if not lo <= v <= hi:
        raise ValueError(f"{name}={v!r} must be in {lo}..{hi}")


class _ParamSignature(wiring.Signature):
    """A signature fully determined by its constructor arguments (``_key``):
    two instances with the same arguments are equal, as
    :meth:`wiring.Signature.__eq__` asks of subclasses."""

    def __eq__(self, other):
        return type(self) is type(other) and self._key == other._key

    def __hash__(self):
        return hash((type(self), self._key))

    def __repr__(self):
        args = ", ".join(f"{k}={v!r}" for k, v in self._key)
        return f"{type(self).__name__}({args})"


class BramPortSignature(_ParamSignature):
    """Xilinx ``BRAM_PORTB``, as an AXI BRAM Controller drives it.

    ``addr`` is a byte address; ``en`` enables the access, ``we`` holds one
    write enable a byte lane, ``din`` the write data, ``dout`` the read data
    (one clock after ``en``), ``rst`` forces ``dout`` to 0.

    Parameters
    ----------
    addr_width : int
        Width of ``addr``, 2 to 32.
    data_width : int
        Width of ``din``/``dout``, a multiple of 8 up to 64.
    clock : bool
        Include ``clk``. Inside the design the memory's port runs in a clock
        domain of its own, which only the top level creates from ``clk``;
        the memories take the port without it.

    Members
    -------
    addr : Out(addr_width)
    clk : Out(1), only with ``clock``
    din : Out(data_width)
    dout : In(data_width)
    en : Out(1)
    we : Out(data_width // 8)
    rst : Out(1)
    """

    def __init__(self, addr_width=32, data_width=32, *, clock=True):
        _check_width("addr_width", addr_width, 2, 32)
        _check_width("data_width", data_width, 8, 64)
        if data_width % 8:
            raise ValueError(f"data_width={data_width!r} must be a multiple of 8")
        if not isinstance(clock, bool):
            raise TypeError(f"clock={clock!r} must be a bool")
        self._key = (("addr_width", addr_width), ("data_width", data_width), ("clock", clock))
        members = {"addr": Out(addr_width)}
        if clock:
            members["clk"] = Out(1)
        members.update({"din": Out(data_width), "dout": In(data_width), "en": Out(1),
                        "we": Out(data_width // 8), "rst": Out(1)})
        super().__init__(members)

    @property
    def addr_width(self):
        return self._key[0][1]

    @property
    def data_width(self):
        return self._key[1][1]


class VideoStreamSignature(_ParamSignature):
    """AXI4-Stream video (UG934) as the source drives it: ``tuser`` marks
    the first beat of a frame, ``tlast`` the last beat of a line; a beat
    moves when ``tvalid`` and ``tready`` are both high.

    Parameters
    ----------
    data_width : int
        Width of ``tdata`` (96 for 4 pixels a clock of RGB888), 8 to 1024.

    Members
    -------
    tdata : Out(data_width)
    tvalid : Out(1)
    tready : In(1)
    tuser, tlast : Out(1)
    """

    def __init__(self, data_width=96):
        _check_width("data_width", data_width, 8, 1024)
        self._key = (("data_width", data_width),)
        super().__init__({"tdata": Out(data_width), "tvalid": Out(1), "tready": In(1),
                          "tuser": Out(1), "tlast": Out(1)})


class AxiLiteSignature(_ParamSignature):
    """AXI4-Lite as the master drives it: the five channels without
    ``awprot``/``arprot`` (optional in AXI4-Lite).

    Parameters
    ----------
    addr_width : int
        Width of ``awaddr``/``araddr``, 3 to 32.
    data_width : int
        32 or 64.

    Members
    -------
    awaddr, awvalid : Out, awready : In
    wdata, wstrb, wvalid : Out, wready : In
    bresp, bvalid : In, bready : Out
    araddr, arvalid : Out, arready : In
    rdata, rresp, rvalid : In, rready : Out
    """

    def __init__(self, addr_width, data_width=32):
        _check_width("addr_width", addr_width, 3, 32)
        if data_width not in (32, 64):
            raise ValueError(f"data_width={data_width!r} must be 32 or 64")
        self._key = (("addr_width", addr_width), ("data_width", data_width))
        super().__init__({
            "awaddr": Out(addr_width), "awvalid": Out(1), "awready": In(1),
            "wdata": Out(data_width), "wstrb": Out(data_width // 8), "wvalid": Out(1),
            "wready": In(1),
            "bresp": In(2), "bvalid": In(1), "bready": Out(1),
            "araddr": Out(addr_width), "arvalid": Out(1), "arready": In(1),
            "rdata": In(data_width), "rresp": In(2), "rvalid": In(1), "rready": Out(1),
        })

    @property
    def addr_width(self):
        return self._key[0][1]


def _as_seen(member):
    """The signature of an interface member as its holder sees it."""
    if not isinstance(member, wiring.Member) or not member.is_signature:
        raise TypeError(f"{member!r} must be an In(...) or Out(...) of a signature")
    return member.signature     # flipped already for In(...)


def flat_members(prefix, member):
    """Flat port members ``prefix + name`` for the interface ``member``.

    Parameters
    ----------
    prefix : str
        E.g. ``"bram_coef_"``.
    member : wiring.Member
        ``In(signature)`` or ``Out(signature)``, as the interface would be
        declared on the component.

    Returns
    -------
    dict
        ``{prefix + name: In(width) or Out(width)}`` in the signature's order
        (nested members joined with ``_``).
    """
    if not isinstance(prefix, str):
        raise TypeError(f"prefix={prefix!r} must be a str")
    return {prefix + "_".join(map(str, path)): sub
            for path, sub in _as_seen(member).members.flatten() if sub.is_port}


def connect_flat(m, outer, prefix, inner):
    """Pass the interface ``inner`` of a sub-component through the flat
    ports ``prefix + name`` of ``outer`` (declared with :func:`flat_members`).

    Every member of ``inner`` is assigned combinationally in its own
    direction, with the usual extension or truncation when the flat port's
    width differs (e.g. a narrower BRAM address at the top level). Members
    of ``inner`` only are connected, so the flat side may have more (a
    ``clk`` the top level uses as a clock).
    """
    for path, member, value in inner.signature.flatten(inner):
        flat = getattr(outer, prefix + "_".join(map(str, path)))
        if member.flow == In:
            m.d.comb += value.eq(flat)
        else:
            m.d.comb += flat.eq(value)
