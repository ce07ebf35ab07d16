// SPDX-License-Identifier: BSD-2-Clause
// C API of the C++ harness around the Verilated mosse_tracker (harness.cpp),
// loaded from Python with ctypes (sim/cosim/cxx_sim.py, which mirrors these
// declarations). Every function takes the opaque handle first; a negative
// return value is one of the MH_E* codes below.
#ifndef MOSSE4K_HARNESS_H
#define MOSSE4K_HARNESS_H

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

// Bumped whenever a signature below changes: the Python side refuses a
// library of another version instead of calling it with the wrong arguments.
#define MH_ABI_VERSION 1

#define MH_OK 0
#define MH_TIMEOUT (-1)      // the clock limit passed before the event
#define MH_EHANDLE (-10)     // null handle
#define MH_EARG (-11)        // a bad argument (null array, out of range value)
#define MH_EPORT (-12)       // no such BRAM port
#define MH_EADDR (-13)       // a BRAM byte address not word aligned or outside the port

// BRAM ports, as sw_ps.ops.PORTS orders them.
#define MH_PORT_PATCH 0
#define MH_PORT_COEF 1

// Stop conditions of mh_run.
#define MH_STOP_IRQ 1u          // irq high
#define MH_STOP_FRAMES_OUT 2u   // frames_out >= target
#define MH_STOP_SOURCE_LOW 4u   // every queued source beat has been presented

typedef struct mh mh_t;

int mh_abi_version(void);
mh_t *mh_create(void);
void mh_free(mh_t *h);

// Counters: mh_counter_count() of them, named by mh_counter_name(i), filled
// in that order by mh_counters (returns how many were written).
int mh_counter_count(void);
const char *mh_counter_name(int i);
int mh_counters(mh_t *h, uint64_t *out, int n);

int mh_set_reset(mh_t *h, int aresetn);
int mh_irq(mh_t *h);
int64_t mh_step(mh_t *h, uint64_t n);
int64_t mh_run_until_irq(mh_t *h, uint64_t max_clocks);
int64_t mh_run(mh_t *h, uint64_t max_clocks, uint32_t stop_mask, uint64_t frames_out_target);

// Video source: n beats of 12 bytes each (most significant byte first, as
// sim.video_io.frame_to_tb_bytes), flags (bit 0 tuser, bit 1 tlast) and the
// idle clocks before each beat, counted from the previous beat's transfer
// (clocks with an empty queue count too; the first beat ever waits none).
// The source holds tvalid and the payload until tready. mh_sof_cycles
// copies the cycle counts at which tuser beats were taken and returns how
// many there were.
int mh_source_push(mh_t *h, const uint8_t *data, const uint8_t *flags, const uint32_t *idle,
                   uint64_t n);
int64_t mh_sof_cycles(mh_t *h, uint64_t *out, uint64_t max);

// Video sink: framing geometry (beats a line, lines a frame; 0 turns the
// framing check off), tready pattern, recording and draining of the output
// beats (12 bytes each, least significant byte first, as the HDL sink writes
// them and sim.video_io.tb_bytes_to_frame reads them).
int mh_sink_config(mh_t *h, uint32_t width_beats, uint32_t height);
int mh_sink_ready(mh_t *h, double probability, uint64_t seed);
int mh_sink_record(mh_t *h, int on);
int64_t mh_sink_available(mh_t *h);
int64_t mh_sink_take(mh_t *h, uint8_t *data, uint8_t *flags, uint64_t max);

// AXI4-Lite master on s_axi_ctrl_*: the response code (0..3) or MH_TIMEOUT.
int mh_axil_write(mh_t *h, uint32_t addr, uint32_t data, uint32_t strb, uint64_t timeout);
int mh_axil_read(mh_t *h, uint32_t addr, uint32_t *data, uint64_t timeout);

// BRAM ports: byte addresses, one word a clock.
int64_t mh_bram_aperture(mh_t *h, int port);
int mh_bram_write(mh_t *h, int port, const uint32_t *addrs, const uint32_t *words,
                  const uint8_t *strbs, uint64_t n);
int mh_bram_read(mh_t *h, int port, const uint32_t *addrs, uint32_t *words, uint64_t n);
// One word (the PS driver's single accesses, without array arguments).
int mh_bram_write1(mh_t *h, int port, uint32_t addr, uint32_t word, uint32_t strb);
int64_t mh_bram_read1(mh_t *h, int port, uint32_t addr);   // the word, or an error code

// The output checker alone, on a recorded sequence of n clocks (valid,
// ready, 12 data bytes and flags a clock): out[0] stream-rule violations,
// out[1] framing errors, out[2] beats, out[3] frames. Lets the tests show
// that the checker the harness runs can fail.
int mh_check_sequence(const uint8_t *valid, const uint8_t *ready, const uint8_t *data,
                      const uint8_t *flags, uint64_t n, uint32_t width_beats, uint32_t height,
                      uint64_t *out);

#ifdef __cplusplus
}
#endif
#endif
