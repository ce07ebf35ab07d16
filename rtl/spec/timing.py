# SPDX-License-Identifier: BSD-2-Clause
"""Video timing of the hardware: the clock, the rasters, the frame budget.

The one definition of these figures: the benches (``sim/bench.py``,
``sim/cosim``) and the HDL bench ``sim/cosim/hdl/tb_mosse.v`` (through its
Verilog parameters, see :func:`bench_parameters`) take them from here.

The PL runs at :data:`CLOCK_HZ` with :data:`PIXELS_PER_CLOCK` pixels a
beat: CTA-861 3840x2160p60 has a 594 MHz pixel clock over a 4400 x 2250
raster, i.e. 148.5 MHz at 4 pixels a clock, 1100 clocks a line and
:data:`FRAME_CLOCKS_4K` clocks a frame.
"""

__all__ = ["CLOCK_HZ", "HALF_PERIOD_NS", "CLOCK_PERIOD_NS", "PIXELS_PER_CLOCK", "RASTERS",
           "pixel_clock",
           "MIN_FRAME_CLOCKS", "FRAME_CLOCKS_4K", "raster", "frame_clocks", "bench_parameters"]

#: The PL's video and processing clock.
CLOCK_HZ = 148_500_000
#: Half a clock period as the HDL bench's clock generator uses it: rounded to
#: the 1 ps time precision of the simulations, so Python and Verilog agree.
HALF_PERIOD_NS = round(0.5e9 / CLOCK_HZ, 3)
#: The simulated clock period (twice the rounded half period).
CLOCK_PERIOD_NS = 2 * HALF_PERIOD_NS
#: Pixels a beat of the video streams (96-bit ``tdata``, RGB888).
PIXELS_PER_CLOCK = 4

#: CTA-861 total raster (active plus blanking) of each standard frame size.
RASTERS = {
    (3840, 2160): (4400, 2250),   # 2160p60
    (1920, 1080): (2200, 1125),   # 1080p60
    (1280, 720): (1650, 750),     # 720p60
}

#: Smaller, non-standard frames get vertical blanking up to this many clocks
#: a frame, so that one frame's processing (about 225 k clocks) fits in it.
MIN_FRAME_CLOCKS = 300_000


def raster(width, height):
    """Total raster ``(h_total, v_total)`` the bench sends a frame size with.

    The standard sizes of :data:`RASTERS` get their CTA-861 raster; any other
    gets about 10 % horizontal blanking (a multiple of the beat) and enough
    vertical blanking for :data:`MIN_FRAME_CLOCKS`.

    Raises
    ------
    ValueError
        A non-positive size, or a width that is not a whole number of beats.
    """
    for name, v in (("width", width), ("height", height)):
        if not isinstance(v, int) or v <= 0:
            raise ValueError(f"{name}={v!r} must be a positive int")
    if width % PIXELS_PER_CLOCK:
        raise ValueError(f"width {width} is not a multiple of {PIXELS_PER_CLOCK} pixels a clock")
    if (width, height) in RASTERS:
        return RASTERS[(width, height)]
    ppc = PIXELS_PER_CLOCK
    h_total = width + max(4 * ppc, (width // 10) // ppc * ppc)
    v_total = max(height + max(4, height // 25), -(-MIN_FRAME_CLOCKS * ppc // h_total))
    return h_total, v_total


def frame_clocks(width, height):
    """Clocks a frame of this size lasts in the bench (its frame period)."""
    h_total, v_total = raster(width, height)
    return h_total * v_total // PIXELS_PER_CLOCK


#: Clocks a 3840x2160p60 frame lasts: the processing budget of a frame.
FRAME_CLOCKS_4K = frame_clocks(3840, 2160)


def pixel_clock(x, y, width, height):
    """Clocks from the start-of-frame beat's transfer to the transfer of the
    beat holding pixel ``(x, y)``, when the source never waits: each line
    lasts ``h_total / PIXELS_PER_CLOCK`` clocks, active beats first."""
    if not (0 <= x < width and 0 <= y < height):
        raise ValueError(f"pixel ({x}, {y}) is outside the {width}x{height} frame")
    h_total, _ = raster(width, height)
    return y * (h_total // PIXELS_PER_CLOCK) + x // PIXELS_PER_CLOCK


def bench_parameters(width, height):
    """Verilog parameters of ``tb_mosse.v`` for a frame size."""
    h_total, v_total = raster(width, height)
    return dict(WIDTH=width, HEIGHT=height, H_TOTAL=h_total, V_TOTAL=v_total,
                PIXELS_PER_CLOCK=PIXELS_PER_CLOCK, HALF_PERIOD=HALF_PERIOD_NS)
