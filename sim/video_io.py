# SPDX-License-Identifier: BSD-2-Clause
"""Raw frame files of the HDL video source and sink (``tb_mosse.v``).

A beat is 4 pixels, each 24 bits in the Xilinx video order (G [7:0],
B [15:8], R [23:16]), pixel 0 in the low bits. The source reads beats with
``$fread`` (first byte = most significant), the sink writes them with
``$fwrite("%u")`` (first byte = least significant), the same on Icarus and
Verilator. These two functions produce and parse exactly those bytes.
"""

import numpy as np

__all__ = ["frame_to_tb_bytes", "tb_bytes_to_frame", "frame_to_beat_ints"]


def _check(frame):
    if not isinstance(frame, np.ndarray) or frame.dtype != np.uint8 or frame.ndim != 3 \
            or frame.shape[2] != 3:
        raise TypeError(f"frame must be a (h, w, 3) uint8 array, got {getattr(frame, 'shape', frame)}")
    if frame.shape[1] % 4:
        raise ValueError(f"frame width {frame.shape[1]} is not a multiple of 4")


def frame_to_tb_bytes(frame):
    """RGB frame -> bytes for the HDL source (most significant byte first)."""
    _check(frame)
    h, w, _ = frame.shape
    gbr = frame[..., [1, 2, 0]]                        # bytes of each pixel, LSB first
    beats = gbr.reshape(h, w // 4, 12)                 # little-endian bytes of each beat
    return np.ascontiguousarray(beats[..., ::-1]).tobytes()


def tb_bytes_to_frame(raw, w, h):
    """Bytes written by the HDL sink -> RGB frame."""
    a = np.frombuffer(raw, dtype=np.uint8)
    if a.size != w * h * 3:
        raise ValueError(f"{a.size} bytes is not a {w}x{h} frame")
    return np.ascontiguousarray(a.reshape(h, w, 3)[..., [2, 0, 1]])


def frame_to_beat_ints(frame):
    """The 96-bit tdata of every beat, as Python ints (for small frames)."""
    raw = frame_to_tb_bytes(frame)
    return [int.from_bytes(raw[i:i + 12], "big") for i in range(0, len(raw), 12)]
