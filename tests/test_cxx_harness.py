# SPDX-License-Identifier: BSD-2-Clause
"""The C++ Verilator harness (sim/cosim/cxx/, sim/cosim/cxx_sim.py, sim/cosim/cxx_run.py).

The system runs are system_tb.system_track's sequence on the harness (the
PS driver's own sequences, the bit-exact model alongside) at 720p and 4K;
the API tests cover the error paths, the register file's answers over the
harness's AXI4-Lite master, back-pressure on the output and the output
checker itself (which must be able to fail).
"""

import numpy as np
import pytest

from rtl.spec import layout, timing
from rtl.spec.params import FixedParams
from rtl.spec.regmap import REGISTERS, by_name
from sim.cosim.cxx_run import CxxTracker, failures, run_system_cxx
from sim.cosim.cxx_sim import CxxSim, check_sequence, raster_beats
from sim.zoom_scene import zoom_frames
from sw_ps import regs


@pytest.fixture(scope="module")
def lib(cxx_library):
    return cxx_library


def _clean(r, frames):
    assert r["frames"] == frames and len(r["steps"]) == frames - 1
    assert failures(r) == [], failures(r)
    assert r["mismatches"] == 0 and r["box_errors"] == 0 and r["stalls"] == 0
    assert r["sink_errors"] == 0 and r["stream_errors"] == 0
    assert r["coef_mismatches"] == 0 and r["h_init_mismatches"] == 0
    assert r["passthrough_errors"] == 0 and r["patch_mismatches"] == 0


def test_system_720p(lib):
    r = run_system_cxx(sequence="reef_haze", frames=4, width=1280, height=720,
                       check_coefs=True, check=False, library=lib)
    _clean(r, 4)


def test_system_720p_scale_paced(lib):
    """The scale search on (three passes a frame): at 720p the core's
    cycles exceed the frame period, so the frames are paced."""
    r = run_system_cxx(sequence="reef_haze", frames=4, width=1280, height=720,
                       check_coefs=True, check=False, library=lib, scale_step=20,
                       scale_margin=1.0, coast_threshold=8.0, paced=True)
    _clean(r, 4)


def test_tracker_scaling_target_rtl_equals_model(lib):
    """A growing target through CxxTracker and FixedTracker with the same
    registers: position, SIZE, SCALE_STATE and POSITION.decim equal frame by
    frame, and the scale does move (up, across a cell size)."""
    from sim.cosim.checks import step_matches
    from sim.model import FixedTracker
    frames, box = zoom_frames(9, 1.04, width=1280, height=720, side=120, shift=3, seed=7,
                              blur=7)
    model = FixedTracker(scale_step=20, scale_margin=0.5).init(frames[0], box)
    ks = {model.decim}
    with CxxTracker(scale_step=20, scale_margin=0.5, library=lib) as rtl:
        rtl.init(frames[0], box)
        for k, f in enumerate(frames[1:], 1):
            _, got = rtl.update(f)
            _, want = model.update(f)
            assert step_matches(rtl.last, model.last), (k, rtl.last, model.last)
            assert got == want, k
            ks.add(model.last.k)
    assert model.n > 0 and len(ks) > 1, (model.n, ks)


@pytest.mark.long
def test_system_4k(lib):
    """4K with the tracker as make eval runs it: scale search and coasting on."""
    r = run_system_cxx(sequence="reef_haze", frames=4, width=3840, height=2160,
                       check_coefs=True, check=False, library=lib, scale_step=20,
                       scale_margin=1.0, coast_threshold=8.0)
    _clean(r, 4)
    print(f"C++ harness at 4K: {r['cycles_per_s']:,.0f} clocks/s clocking the model, "
          f"{r['wall_cycles_per_s']:,.0f} clocks/s wall, {r['wall_s']:.1f} s")


# -- the API ------------------------------------------------------------------------------


@pytest.fixture
def sim(lib):
    with CxxSim(1280, 720, library=lib) as s:
        s.reset()
        yield s


def _one_line_error(exc_type, fn, *args, match=None):
    with pytest.raises(exc_type, match=match) as e:
        fn(*args)
    assert "\n" not in str(e.value), str(e.value)
    return str(e.value)


def test_bad_port_and_address_are_one_line(sim):
    _one_line_error(ValueError, sim.bram_read, "nope", [0], match="port 'nope' is not one of")
    _one_line_error(ValueError, sim.read32, "nope", 0, match="port 'nope'")
    _one_line_error(ValueError, sim.bram_read, "patch", [0, 6], match="address 6 is not")
    ap = layout.coef_aperture(FixedParams())
    assert sim.bram_aperture("coef") == ap
    assert sim.bram_aperture("patch") == layout.patch_aperture(FixedParams())
    _one_line_error(ValueError, sim.write32, "coef", ap, 1, match=f"address {ap} is not")
    _one_line_error(ValueError, sim.bram_write, "coef", [-4], [1], match="address -4 is not")
    _one_line_error(ValueError, sim.axil_read, 0x2, match="not a word-aligned")
    _one_line_error(ValueError, sim.run, -1)
    _one_line_error(ValueError, sim.sink_ready, 0.0)
    sim.close()
    _one_line_error(RuntimeError, sim.step, 1, match="closed")


def test_axil_answers_as_the_register_map_says(sim):
    from rtl.axil_regs import RESP_OKAY, RESP_SLVERR
    ident = regs.offset("ID")
    assert sim.axil_read(ident) == (by_name("ID").reset, RESP_OKAY)
    # "ro: writes are accepted and ignored (OKAY)" (rtl/spec/regmap.py)
    assert by_name("ID").access == "ro"
    assert sim.axil_write(ident, 0x12345678) == RESP_OKAY
    assert sim.axil_read(ident) == (by_name("ID").reset, RESP_OKAY)
    # "Addresses outside the map answer SLVERR on both channels"
    hole = next(a for a in range(0, 1 << 12, 4) if a not in {r.offset for r in REGISTERS})
    assert sim.axil_write(hole, 1) == RESP_SLVERR
    assert sim.axil_read(hole)[1] == RESP_SLVERR
    # a timed-out read's late answer is not taken for the next one's
    assert sim.axil_read(ident, timeout=1)[1] == -1
    assert sim.axil_read(regs.offset("CONFIG"))[0] != by_name("ID").reset
    assert sim.axil_read(ident) == (by_name("ID").reset, RESP_OKAY)


def test_back_pressure_keeps_the_frame(sim, rng):
    seed = int(rng.integers(1 << 32))
    print(f"sink ready seed {seed}")
    frame = rng.integers(0, 256, (720, 1280, 3), dtype=np.uint8)
    sim.sink_ready(0.3, seed)
    sim.queue_frame(frame)
    sim.run_until_frames_out(1, 20 * sim.frame_clocks)
    c = sim.counters()
    out = sim.take_frame()
    assert out is not None and np.array_equal(out, frame), f"seed {seed}"
    assert c["stream_errors"] == 0 and c["sink_errors"] == 0, f"seed {seed}: {c}"
    assert c["stalls"] > 0, f"seed {seed}: the back-pressure never reached the input"


def test_full_rate_4k_frames(lib, rng):
    """3840x2160 frames with no blanking at all, a beat on every clock: the
    input's tready never falls, the output equals the input (tracking off),
    and a patch captured from such a frame equals the model's."""
    from sim.cosim.cxx_run import CxxRunner
    from sim.model import FixedTracker
    from sw_ps import driver
    p = FixedParams()
    frame = rng.integers(0, 256, (2160, 3840, 3), dtype=np.uint8)
    data, flags, idle = raster_beats(frame)
    idle[:] = 0
    with CxxSim(3840, 2160, library=lib) as s:
        s.reset()
        s.push_beats(data, flags, idle)
        s.run_until_frames_out(1, 2 * s.frame_clocks)
        assert np.array_equal(s.take_frame(), frame), "tracking off: output != input"
        x0, y0 = 1901, 1003
        runner = CxxRunner(s)
        runner.run(driver.check_config(p))
        runner.run(driver.configure(x0, y0, 64, 64))

        # the capture takes the next frame that starts after the command has
        # reached the core: a few idle clocks before it, then full rate again
        lead = idle.copy()
        lead[0] = 1000

        def feed(op):
            if op.cause == "patch_done":
                s.push_beats(data, flags, lead)

        patch = runner.run(driver.capture_patch(p), before_wait=feed)
        np.testing.assert_array_equal(patch, FixedTracker(p).patch(frame, x0, y0))
        s.run_until_frames_out(2, 2 * s.frame_clocks)
        assert np.array_equal(s.take_frame(), frame), "capture frame: output != input"
        c = s.counters()
        assert c["stalls"] == 0, f"tready fell for {c['stalls']} clocks at full rate"
        assert c["stream_errors"] == 0 and c["sink_errors"] == 0, c


def test_source_follows_the_raster(sim, rng):
    frame = rng.integers(0, 256, (720, 1280, 3), dtype=np.uint8)
    sim.queue_frame(frame)
    sim.queue_frame(frame)
    sim.run_until_frames_out(2, 3 * sim.frame_clocks)
    sof = sim.sof_cycles()
    # whole clocks a line, as tb_mosse.v's H_TOTAL / PIXELS_PER_CLOCK (412 at 720p)
    h_total, v_total = timing.raster(1280, 720)
    assert len(sof) == 2 and sof[1] - sof[0] == v_total * (h_total // timing.PIXELS_PER_CLOCK)


# -- the output checker can fail --------------------------------------------------------------


def _stream(flags, valid, ready, data=None):
    n = len(flags)
    data = np.arange(n * 12, dtype=np.uint8).reshape(n, 12) if data is None else data
    return dict(valid=np.array(valid, np.uint8), ready=np.array(ready, np.uint8), data=data,
                flags=np.array(flags, np.uint8))


def test_checker_passes_a_good_stream(lib):
    # a 2x2-beat frame, stalled on its second beat (held, unchanged)
    s = _stream([1, 2, 2, 0, 2], [1, 1, 1, 1, 1], [1, 0, 1, 1, 1])
    s["data"][2] = s["data"][1]
    assert check_sequence(**s, width_beats=2, height=2, library=lib) == dict(
        stream_errors=0, sink_errors=0, beats=4, frames=1)


@pytest.mark.parametrize("case", ["valid dropped", "data changed", "flags changed"])
def test_checker_finds_a_stream_rule_broken(lib, case):
    s = _stream([1, 2, 2, 0, 2], [1, 1, 1, 1, 1], [1, 0, 1, 1, 1])
    s["data"][2] = s["data"][1]
    if case == "valid dropped":
        s["valid"][2] = 0
    elif case == "data changed":
        s["data"][2, 5] ^= 1
    else:
        s["flags"][2] = 0
    assert check_sequence(**s, width_beats=2, height=2, library=lib)["stream_errors"] == 1


@pytest.mark.parametrize("flags", [[1, 2, 1, 2], [1, 0, 0, 2], [0, 2, 0, 2]],
                         ids=["tuser mid frame", "tlast missing", "tuser missing"])
def test_checker_finds_bad_framing(lib, flags):
    s = _stream(flags, [1] * 4, [1] * 4)
    assert check_sequence(**s, width_beats=2, height=2, library=lib)["sink_errors"] >= 1


def test_harness_checker_sees_a_frame_of_the_wrong_size(sim, rng):
    """The same checker on the design's output, on a deliberately wrong stimulus:
    640-pixel lines into a sink that expects 1280."""
    frame = rng.integers(0, 256, (720, 640, 3), dtype=np.uint8)
    sim.push_beats(*raster_beats(frame))
    sim.step(timing.frame_clocks(640, 720))
    assert sim.counters()["sink_errors"] > 0


def test_tracker_interface(lib):
    from sim.model import FixedTracker
    from sim.scenes import get_scene
    scene = get_scene("reef_haze", width=1280, height=720)
    ref = FixedTracker().init(scene.frame(0), scene.box(0))
    with CxxTracker(library=lib) as t:
        t.init(scene.frame(0), scene.box(0))
        ok, box = t.update(scene.frame(1))
        want_ok, want = ref.update(scene.frame(1))
        assert ok and np.allclose(box, want)
        assert t.last.psr == ref.last.psr and t.last.stalls == 0
    assert t.bench is None


def test_tracker_refuses_a_frame_larger_than_the_build(lib):
    with CxxTracker(library=lib) as t, pytest.raises(ValueError, match=r"frame 4200x2160 is "
                                                                       r"larger than the 4096"):
        t.init(np.zeros((2160, 4200, 3), np.uint8), (100, 100, 40, 40))
    assert t.bench is None       # nothing was started


@pytest.mark.parametrize("kw, bad", [(dict(psr_threshold=-1.0), "psr_threshold"),
                                     (dict(coast_threshold="8"), "coast_threshold"),
                                     (dict(scale_step=256), "scale_step"),
                                     (dict(scale_step=2.0), "scale_step"),
                                     (dict(scale_margin=-0.5), "scale_margin")])
def test_rtl_trackers_refuse_bad_settings_in_one_line(kw, bad):
    from sim.cosim.rtl_run import RtlTracker
    for cls in (CxxTracker, RtlTracker):
        msg = _one_line_error(ValueError, lambda: cls(**kw))
        assert msg.startswith(f"{bad}="), (cls.__name__, msg)
