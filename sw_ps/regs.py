# SPDX-License-Identifier: BSD-2-Clause
"""The PS driver's view of the control registers (``s_axi_ctrl``).

Offsets and field constants are written out here as a driver author would
(the C side uses the generated ``mosse4k_regs.h``); ``tests/test_regmap.py``
checks every one against :data:`rtl.spec.regmap.REGISTERS`, in both directions.

Naming: ``<REG>`` is the byte offset, ``<REG>_<FIELD>_SHIFT`` and
``<REG>_<FIELD>_MASK`` (in place) locate every field, and a one-bit field
also has ``<REG>_<FIELD>`` = its bit. :data:`ACCESS` and :data:`FIELDS`
describe each register for :class:`Regs`; :func:`pack` and :func:`unpack`
convert between field values and words (the one place the driver packs
fields: :class:`Regs` and the sans-IO sequences of :mod:`sw_ps.driver`).
"""

import numbers

__all__ = ["Regs", "ACCESS", "FIELDS", "SIGNED", "ID_VALUE", "offset", "locate", "pack",
           "unpack"]

#: What ID reads: "MOS4".
ID_VALUE = 0x4D4F5334

# -- offsets -------------------------------------------------------------------
ID = 0x000
CONFIG = 0x004
CONTROL = 0x008
COMMAND = 0x00C
STATUS = 0x010
IRQ_STATUS = 0x014
IRQ_ENABLE = 0x018
INIT_POS = 0x020
POSITION = 0x024
FRAME_COUNT = 0x028
PEAK = 0x02C
PSR = 0x030
PSR_THRESHOLD = 0x034
CYCLES = 0x038
FLAGS = 0x03C
FRAME_SIZE = 0x040
ERR_TLAST = 0x044
ERR_SOF = 0x048
GREY_WEIGHTS = 0x050
BOX_COLOUR = 0x054
BOX_SIZE = 0x058
COAST_THRESHOLD = 0x05C
COAST = 0x060
VELOCITY = 0x064
SCALE = 0x068
SIZE = 0x06C
SCALE_STATE = 0x070
LATENCY = 0x074

# -- ID (ro) ---------------------------------------------------------------------
ID_ID_SHIFT = 0
ID_ID_MASK = 0xFFFFFFFF

# -- CONFIG (ro, constants of the bitstream) -----------------------------------------
CONFIG_LOG2_WIN_W_SHIFT = 0
CONFIG_LOG2_WIN_W_MASK = 0xF << 0
CONFIG_LOG2_WIN_H_SHIFT = 4
CONFIG_LOG2_WIN_H_MASK = 0xF << 4
CONFIG_FFT_WIDTH_SHIFT = 8
CONFIG_FFT_WIDTH_MASK = 0x3F << 8
CONFIG_COEF_WIDTH_SHIFT = 14
CONFIG_COEF_WIDTH_MASK = 0x7F << 14
CONFIG_GREY_BITS_SHIFT = 21
CONFIG_GREY_BITS_MASK = 0x1F << 21
CONFIG_DECIM_MAX_SHIFT = 26
CONFIG_DECIM_MAX_MASK = 0x7 << 26

# -- CONTROL (rw) ----------------------------------------------------------------
CONTROL_OPERATE = 1 << 0
CONTROL_OPERATE_SHIFT = 0
CONTROL_OPERATE_MASK = CONTROL_OPERATE
CONTROL_TRACK = 1 << 1
CONTROL_TRACK_SHIFT = 1
CONTROL_TRACK_MASK = CONTROL_TRACK
CONTROL_UPDATE = 1 << 2
CONTROL_UPDATE_SHIFT = 2
CONTROL_UPDATE_MASK = CONTROL_UPDATE
CONTROL_BOX_EN = 1 << 3
CONTROL_BOX_EN_SHIFT = 3
CONTROL_BOX_EN_MASK = CONTROL_BOX_EN

# -- COMMAND (wo, self-clearing) ---------------------------------------------------
COMMAND_CAPTURE_PATCH = 1 << 0
COMMAND_CAPTURE_PATCH_SHIFT = 0
COMMAND_CAPTURE_PATCH_MASK = COMMAND_CAPTURE_PATCH
COMMAND_H_FROM_PS = 1 << 1
COMMAND_H_FROM_PS_SHIFT = 1
COMMAND_H_FROM_PS_MASK = COMMAND_H_FROM_PS
COMMAND_SOFT_RESET = 1 << 2
COMMAND_SOFT_RESET_SHIFT = 2
COMMAND_SOFT_RESET_MASK = COMMAND_SOFT_RESET
COMMAND_START_AT_INIT = 1 << 3
COMMAND_START_AT_INIT_SHIFT = 3
COMMAND_START_AT_INIT_MASK = COMMAND_START_AT_INIT

# -- STATUS (ro) -----------------------------------------------------------------
STATUS_BUSY = 1 << 0
STATUS_BUSY_SHIFT = 0
STATUS_BUSY_MASK = STATUS_BUSY
STATUS_PATCH_READY = 1 << 1
STATUS_PATCH_READY_SHIFT = 1
STATUS_PATCH_READY_MASK = STATUS_PATCH_READY
STATUS_H_READY = 1 << 2
STATUS_H_READY_SHIFT = 2
STATUS_H_READY_MASK = STATUS_H_READY
STATUS_IN_SYNC = 1 << 3
STATUS_IN_SYNC_SHIFT = 3
STATUS_IN_SYNC_MASK = STATUS_IN_SYNC
STATUS_UPDATED = 1 << 4
STATUS_UPDATED_SHIFT = 4
STATUS_UPDATED_MASK = STATUS_UPDATED
STATUS_COASTING = 1 << 5
STATUS_COASTING_SHIFT = 5
STATUS_COASTING_MASK = STATUS_COASTING

# -- IRQ_STATUS (w1c) and IRQ_ENABLE (rw): same bits -----------------------------------
IRQ_STATUS_FRAME_DONE = 1 << 0
IRQ_STATUS_FRAME_DONE_SHIFT = 0
IRQ_STATUS_FRAME_DONE_MASK = IRQ_STATUS_FRAME_DONE
IRQ_STATUS_PATCH_DONE = 1 << 1
IRQ_STATUS_PATCH_DONE_SHIFT = 1
IRQ_STATUS_PATCH_DONE_MASK = IRQ_STATUS_PATCH_DONE
IRQ_STATUS_H_DONE = 1 << 2
IRQ_STATUS_H_DONE_SHIFT = 2
IRQ_STATUS_H_DONE_MASK = IRQ_STATUS_H_DONE
IRQ_STATUS_ERROR = 1 << 3
IRQ_STATUS_ERROR_SHIFT = 3
IRQ_STATUS_ERROR_MASK = IRQ_STATUS_ERROR
IRQ_STATUS_POSITION = 1 << 4
IRQ_STATUS_POSITION_SHIFT = 4
IRQ_STATUS_POSITION_MASK = IRQ_STATUS_POSITION

IRQ_ENABLE_FRAME_DONE = 1 << 0
IRQ_ENABLE_FRAME_DONE_SHIFT = 0
IRQ_ENABLE_FRAME_DONE_MASK = IRQ_ENABLE_FRAME_DONE
IRQ_ENABLE_PATCH_DONE = 1 << 1
IRQ_ENABLE_PATCH_DONE_SHIFT = 1
IRQ_ENABLE_PATCH_DONE_MASK = IRQ_ENABLE_PATCH_DONE
IRQ_ENABLE_H_DONE = 1 << 2
IRQ_ENABLE_H_DONE_SHIFT = 2
IRQ_ENABLE_H_DONE_MASK = IRQ_ENABLE_H_DONE
IRQ_ENABLE_ERROR = 1 << 3
IRQ_ENABLE_ERROR_SHIFT = 3
IRQ_ENABLE_ERROR_MASK = IRQ_ENABLE_ERROR
IRQ_ENABLE_POSITION = 1 << 4
IRQ_ENABLE_POSITION_SHIFT = 4
IRQ_ENABLE_POSITION_MASK = IRQ_ENABLE_POSITION

# -- INIT_POS (rw) and POSITION (ro): x in [12:0], y in [27:16], decim in [30:28] --------
INIT_POS_X_SHIFT = 0
INIT_POS_X_MASK = 0x1FFF << 0
INIT_POS_Y_SHIFT = 16
INIT_POS_Y_MASK = 0xFFF << 16
INIT_POS_DECIM_SHIFT = 28
INIT_POS_DECIM_MASK = 0x7 << 28

POSITION_X_SHIFT = 0
POSITION_X_MASK = 0x1FFF << 0
POSITION_Y_SHIFT = 16
POSITION_Y_MASK = 0xFFF << 16
POSITION_DECIM_SHIFT = 28
POSITION_DECIM_MASK = 0x7 << 28

# -- 32-bit counters and values ------------------------------------------------------
FRAME_COUNT_COUNT_SHIFT = 0
FRAME_COUNT_COUNT_MASK = 0xFFFFFFFF
PEAK_VALUE_SHIFT = 0
PEAK_VALUE_MASK = 0xFFFFFFFF          # signed Q7.24
PSR_VALUE_SHIFT = 0
PSR_VALUE_MASK = 0xFFFFFFFF           # unsigned Q16.16
PSR_THRESHOLD_VALUE_SHIFT = 0
PSR_THRESHOLD_VALUE_MASK = 0xFFFFFFFF
CYCLES_COUNT_SHIFT = 0
CYCLES_COUNT_MASK = 0xFFFFFFFF

# -- FLAGS (w1c) -------------------------------------------------------------------
FLAGS_FFT_OVERFLOW = 1 << 0
FLAGS_FFT_OVERFLOW_SHIFT = 0
FLAGS_FFT_OVERFLOW_MASK = FLAGS_FFT_OVERFLOW
FLAGS_CMUL_OVERFLOW = 1 << 1
FLAGS_CMUL_OVERFLOW_SHIFT = 1
FLAGS_CMUL_OVERFLOW_MASK = FLAGS_CMUL_OVERFLOW
FLAGS_COEF_SATURATED = 1 << 2
FLAGS_COEF_SATURATED_SHIFT = 2
FLAGS_COEF_SATURATED_MASK = FLAGS_COEF_SATURATED
FLAGS_DIV_BY_ZERO = 1 << 3
FLAGS_DIV_BY_ZERO_SHIFT = 3
FLAGS_DIV_BY_ZERO_MASK = FLAGS_DIV_BY_ZERO
FLAGS_PRE_OVERFLOW = 1 << 4
FLAGS_PRE_OVERFLOW_SHIFT = 4
FLAGS_PRE_OVERFLOW_MASK = FLAGS_PRE_OVERFLOW
FLAGS_OVERRUN = 1 << 5
FLAGS_OVERRUN_SHIFT = 5
FLAGS_OVERRUN_MASK = FLAGS_OVERRUN
FLAGS_FRAMING = 1 << 6
FLAGS_FRAMING_SHIFT = 6
FLAGS_FRAMING_MASK = FLAGS_FRAMING
FLAGS_FFT_FRAMING = 1 << 7
FLAGS_FFT_FRAMING_SHIFT = 7
FLAGS_FFT_FRAMING_MASK = FLAGS_FFT_FRAMING
FLAGS_SIZE_CHANGED = 1 << 8
FLAGS_SIZE_CHANGED_SHIFT = 8
FLAGS_SIZE_CHANGED_MASK = FLAGS_SIZE_CHANGED
FLAGS_POS_CLAMPED = 1 << 9
FLAGS_POS_CLAMPED_SHIFT = 9
FLAGS_POS_CLAMPED_MASK = FLAGS_POS_CLAMPED
FLAGS_PS_WRITE_REFUSED = 1 << 10
FLAGS_PS_WRITE_REFUSED_SHIFT = 10
FLAGS_PS_WRITE_REFUSED_MASK = FLAGS_PS_WRITE_REFUSED

# -- FRAME_SIZE (ro) -----------------------------------------------------------------
FRAME_SIZE_WIDTH_SHIFT = 0
FRAME_SIZE_WIDTH_MASK = 0x1FFF << 0
FRAME_SIZE_HEIGHT_SHIFT = 16
FRAME_SIZE_HEIGHT_MASK = 0xFFF << 16

# -- framing error counters (ro, 16-bit halves) ------------------------------------------
ERR_TLAST_EARLY_SHIFT = 0
ERR_TLAST_EARLY_MASK = 0xFFFF << 0
ERR_TLAST_LATE_SHIFT = 16
ERR_TLAST_LATE_MASK = 0xFFFF << 16
ERR_SOF_MISSING_SHIFT = 0
ERR_SOF_MISSING_MASK = 0xFFFF << 0
ERR_SOF_MID_FRAME_SHIFT = 16
ERR_SOF_MID_FRAME_MASK = 0xFFFF << 16

# -- video overlay (rw) ----------------------------------------------------------------
GREY_WEIGHTS_R_SHIFT = 0
GREY_WEIGHTS_R_MASK = 0xFF << 0
GREY_WEIGHTS_G_SHIFT = 8
GREY_WEIGHTS_G_MASK = 0xFF << 8
GREY_WEIGHTS_B_SHIFT = 16
GREY_WEIGHTS_B_MASK = 0xFF << 16

BOX_COLOUR_B_SHIFT = 0
BOX_COLOUR_B_MASK = 0xFF << 0
BOX_COLOUR_G_SHIFT = 8
BOX_COLOUR_G_MASK = 0xFF << 8
BOX_COLOUR_R_SHIFT = 16
BOX_COLOUR_R_MASK = 0xFF << 16

BOX_SIZE_W_SHIFT = 0
BOX_SIZE_W_MASK = 0xFFF << 0
BOX_SIZE_H_SHIFT = 16
BOX_SIZE_H_MASK = 0xFFF << 16
BOX_SIZE_THICKNESS_SHIFT = 28
BOX_SIZE_THICKNESS_MASK = 0x3 << 28     # thickness - 1

# -- occlusion hold -------------------------------------------------------------------
COAST_THRESHOLD_VALUE_SHIFT = 0
COAST_THRESHOLD_VALUE_MASK = 0xFFFFFFFF   # unsigned, the PSR's format
COAST_RATE_SHIFT = 0
COAST_RATE_MASK = 0xF << 0                # 1/16
VELOCITY_X_SHIFT = 0
VELOCITY_X_MASK = 0xFFFF << 0             # signed Q11.4 pixels a frame
VELOCITY_Y_SHIFT = 16
VELOCITY_Y_MASK = 0xFFFF << 16

# -- scale search ---------------------------------------------------------------------
SCALE_STEP_SHIFT = 0
SCALE_STEP_MASK = 0xFF << 0               # 1/1024; 0 turns the search off
SCALE_LIMIT_SHIFT = 8
SCALE_LIMIT_MASK = 0x7F << 8              # net scale steps
SCALE_MARGIN_SHIFT = 16
SCALE_MARGIN_MASK = 0xFFFF << 16          # PSR, Q8.8
SIZE_W_SHIFT = 0
SIZE_W_MASK = 0xFFFF << 0                 # Q12.4 pixels
SIZE_H_SHIFT = 16
SIZE_H_MASK = 0xFFFF << 16
SCALE_STATE_Z_SHIFT = 0
SCALE_STATE_Z_MASK = 0xFFFF << 0          # Q.scale_frac cells a sample
SCALE_STATE_N_SHIFT = 16
SCALE_STATE_N_MASK = 0xFF << 16           # signed
LATENCY_COUNT_SHIFT = 0
LATENCY_COUNT_MASK = 0xFFFFFFFF

#: Access kind of every register.
ACCESS = {
    "ID": "ro", "CONFIG": "ro", "CONTROL": "rw", "COMMAND": "wo", "STATUS": "ro",
    "IRQ_STATUS": "w1c", "IRQ_ENABLE": "rw", "INIT_POS": "rw", "POSITION": "ro",
    "FRAME_COUNT": "ro", "PEAK": "ro", "PSR": "ro", "PSR_THRESHOLD": "rw", "CYCLES": "ro",
    "FLAGS": "w1c", "FRAME_SIZE": "ro", "ERR_TLAST": "ro", "ERR_SOF": "ro",
    "GREY_WEIGHTS": "rw", "BOX_COLOUR": "rw", "BOX_SIZE": "rw",
    "COAST_THRESHOLD": "rw", "COAST": "rw", "VELOCITY": "ro",
    "SCALE": "rw", "SIZE": "ro", "SCALE_STATE": "ro", "LATENCY": "ro",
}

#: Field names of every register, lowest bit first.
FIELDS = {
    "ID": ("id",),
    "CONFIG": ("log2_win_w", "log2_win_h", "fft_width", "coef_width", "grey_bits",
               "decim_max"),
    "CONTROL": ("operate", "track", "update", "box_en"),
    "COMMAND": ("capture_patch", "h_from_ps", "soft_reset", "start_at_init"),
    "STATUS": ("busy", "patch_ready", "h_ready", "in_sync", "updated", "coasting"),
    "IRQ_STATUS": ("frame_done", "patch_done", "h_done", "error", "position"),
    "IRQ_ENABLE": ("frame_done", "patch_done", "h_done", "error", "position"),
    "INIT_POS": ("x", "y", "decim"),
    "POSITION": ("x", "y", "decim"),
    "FRAME_COUNT": ("count",),
    "PEAK": ("value",),
    "PSR": ("value",),
    "PSR_THRESHOLD": ("value",),
    "CYCLES": ("count",),
    "FLAGS": ("fft_overflow", "cmul_overflow", "coef_saturated", "div_by_zero",
              "pre_overflow", "overrun", "framing", "fft_framing", "size_changed",
              "pos_clamped", "ps_write_refused"),
    "FRAME_SIZE": ("width", "height"),
    "ERR_TLAST": ("early", "late"),
    "ERR_SOF": ("missing", "mid_frame"),
    "GREY_WEIGHTS": ("r", "g", "b"),
    "BOX_COLOUR": ("b", "g", "r"),
    "BOX_SIZE": ("w", "h", "thickness"),
    "COAST_THRESHOLD": ("value",),
    "COAST": ("rate",),
    "VELOCITY": ("x", "y"),
    "SCALE": ("step", "limit", "margin"),
    "SIZE": ("w", "h"),
    "SCALE_STATE": ("z", "n"),
    "LATENCY": ("count",),
}


#: Fields holding two's-complement values: :func:`unpack` sign-extends them.
SIGNED = frozenset({("PEAK", "value"), ("VELOCITY", "x"), ("VELOCITY", "y"),
                    ("SCALE_STATE", "n")})


def offset(name):
    """Byte offset of register ``name``."""
    if name not in ACCESS:
        raise KeyError(f"no register {name!r}")
    return globals()[name]


def locate(name, field):
    """``(shift, mask)`` of ``field`` of register ``name``; mask in place."""
    if name not in FIELDS:
        raise KeyError(f"no register {name!r}")
    if field not in FIELDS[name]:
        raise KeyError(f"register {name} has no field {field!r} (fields: {FIELDS[name]})")
    key = f"{name}_{field.upper()}"
    return globals()[key + "_SHIFT"], globals()[key + "_MASK"]


def pack(name, fields, base=0):
    """The word of register ``name`` with ``fields`` set in ``base``.

    Parameters
    ----------
    name : str
    fields : dict
        ``{field: value}``; a signed field (:data:`SIGNED`) takes negative values.
    base : int
        The other bits (0, or the register's current word for a
        read-modify-write).

    Raises
    ------
    KeyError
        Unknown register or field.
    ValueError
        A value that does not fit its field.
    """
    word = int(base)
    for f, value in fields.items():
        shift, mask = locate(name, f)
        width = bin(mask).count("1")
        lo = -(1 << (width - 1)) if (name, f) in SIGNED else 0
        if not isinstance(value, numbers.Integral) or not lo <= value <= mask >> shift:
            raise ValueError(f"{name}.{f}={value!r} does not fit {width} bits")
        word = (word & ~mask) | ((int(value) << shift) & mask)
    return word


def unpack(name, word):
    """Every field of register ``name`` in ``word``, as a dict (signed fields sign-extended)."""
    if name not in FIELDS:
        raise KeyError(f"no register {name!r}")
    out = {}
    for f in FIELDS[name]:
        shift, mask = locate(name, f)
        v = (int(word) & mask) >> shift
        if (name, f) in SIGNED:
            top = 1 << (bin(mask).count("1") - 1)
            v -= (v & top) << 1
        out[f] = v
    return out


class Regs:
    """Named access to the control registers over a 32-bit bus.

    Parameters
    ----------
    bus : object
        Anything with ``read32(addr) -> int`` and ``write32(addr, value,
        strb=0xF)``, addresses relative to the register window.

    ``write("CONTROL", ...)`` is a read-modify-write; ``write("FLAGS",
    framing=1)`` clears FLAGS.framing only.

    Examples
    --------
    >>> regs = Regs(bus)                               # doctest: +SKIP
    >>> regs.write("INIT_POS", x=1920, y=1080)         # doctest: +SKIP
    >>> regs.write("CONTROL", operate=1, track=1)      # doctest: +SKIP
    >>> regs.write("FLAGS", framing=1)                 # doctest: +SKIP
    >>> regs.field("POSITION", "x")                    # doctest: +SKIP
    """

    def __init__(self, bus):
        for method in ("read32", "write32"):
            if not callable(getattr(bus, method, None)):
                raise TypeError(f"bus {bus!r} has no {method}() method")
        self.bus = bus

    offset = staticmethod(offset)
    locate = staticmethod(locate)

    def read(self, name):
        """The 32-bit word of register ``name``."""
        return int(self.bus.read32(self.offset(name)))

    def field(self, name, field):
        """The value of one field, read from the bus."""
        self.locate(name, field)
        return unpack(name, self.read(name))[field]

    def fields(self, name):
        """Every field of register ``name`` as a dict, from one read."""
        return unpack(name, self.read(name))

    def write(self, name, **fields):
        """Write fields of register ``name``.

        ``rw`` registers are read, modified and written back, so fields not
        named keep their value. ``w1c`` and ``wo`` registers get exactly the
        named fields (zeros elsewhere: clears / fires nothing else).

        Raises
        ------
        KeyError
            Unknown register or field.
        ValueError
            A read-only register, no fields, or a value that does not fit.
        """
        access = ACCESS.get(name)
        if access is None:
            raise KeyError(f"no register {name!r}")
        if access == "ro":
            raise ValueError(f"register {name} is read only")
        if not fields:
            raise ValueError(f"write({name!r}) names no field")
        for f in fields:
            self.locate(name, f)      # unknown fields fail before any bus access
        word = pack(name, fields, self.read(name) if access == "rw" else 0)
        self.bus.write32(self.offset(name), word)
        return word

    def write_raw(self, name, word, strb=0xF):
        """Write a whole word (no read-modify-write)."""
        if not 0 <= word <= 0xFFFFFFFF:
            raise ValueError(f"word {word!r} is not 32 bits")
        self.bus.write32(self.offset(name), word, strb)
