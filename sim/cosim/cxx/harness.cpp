// SPDX-License-Identifier: BSD-2-Clause
// C++ harness around the Verilated mosse_tracker for long runs of the whole
// design: the clock, an AXI4-Stream video source and sink, an AXI4-Lite
// master and the two native BRAM ports, all advanced in one loop so that no
// Python runs on any clock. The C API is in harness.h; sim/cosim/cxx_sim.py
// builds this file with the Verilated model and loads it with ctypes.
//
// One clock is two evaluations: aclk low with this clock's inputs (so that
// outputs depending combinationally on inputs, e.g. a ready, settle before
// the handshakes are decided), then aclk high (the edge). Handshakes are
// taken from the values seen just before the edge, as a flip-flop would.
#include "harness.h"

#include <chrono>
#include <cstring>
#include <vector>

#include "Vmosse_tracker.h"
#include "verilated.h"

// Address bits of the two BRAM ports: passed by the build, which reads them
// from the emitted Verilog (cxx_sim.py), so a change of the design is seen.
#ifndef MH_PATCH_ABITS
#error "MH_PATCH_ABITS (bram_patch_addr width) must be defined by the build"
#endif
#ifndef MH_COEF_ABITS
#error "MH_COEF_ABITS (bram_coef_addr width) must be defined by the build"
#endif
#ifndef MH_CTRL_ABITS
#error "MH_CTRL_ABITS (s_axi_ctrl_awaddr width) must be defined by the build"
#endif

namespace {

constexpr int BEAT_BYTES = 12;
constexpr int BEAT_WORDS = 3;

// AXI4-Stream rules and video framing of one stream, checked clock by clock.
// The same object checks the design's output in the harness and replays a
// recorded sequence in mh_check_sequence.
struct StreamChecker {
    bool stalled = false;            // tvalid & !tready at the last clock
    uint32_t held[BEAT_WORDS] = {};  // the payload then
    uint8_t held_flags = 0;
    uint64_t rule_errors = 0;
    uint32_t width_beats = 0, height = 0, x = 0, y = 0;
    uint64_t framing_errors = 0, beats = 0, frames = 0;

    void configure(uint32_t w, uint32_t h) {
        width_beats = w;
        height = h;
        x = y = 0;
    }

    // One clock; returns whether a beat was transferred.
    bool clock(bool valid, bool ready, const uint32_t *data, uint8_t flags) {
        // once offered, a beat must stay, unchanged, until it is taken
        if (stalled && (!valid || std::memcmp(data, held, sizeof held) != 0 ||
                        flags != held_flags))
            ++rule_errors;
        stalled = valid && !ready;
        if (stalled) {
            std::memcpy(held, data, sizeof held);
            held_flags = flags;
        }
        if (valid && ready) beat(flags);
        return valid && ready;
    }

    // Framing as tb_mosse.v's sink checks it: tuser on a frame's first beat
    // only, tlast on each line's last beat only; one error a bad beat.
    void beat(uint8_t flags) {
        ++beats;
        if (width_beats == 0 || height == 0) return;
        bool user = flags & 1, last = flags & 2;
        if (user != (x == 0 && y == 0) || last != (x == width_beats - 1)) ++framing_errors;
        if (++x == width_beats) {
            x = 0;
            if (++y == height) {
                y = 0;
                ++frames;
            }
        }
    }
};

// The source's queue: beats in Verilator's word order (word 0 = tdata[31:0]).
struct Source {
    std::vector<uint32_t> data;
    std::vector<uint8_t> flags;
    std::vector<uint32_t> idle;
    size_t head = 0;           // next beat to present
    bool loaded = false;       // a beat is being presented (or waits out its idle clocks)
    size_t cur = 0;
    uint32_t wait = 0;         // idle clocks left before the current beat
    uint64_t stalls = 0, beats = 0, frames = 0;
    bool any_sent = false;     // a beat has been transferred
    uint64_t last_sent = 0;    // the cycle count after the last transfer's edge
    std::vector<uint64_t> sof_cycles;

    size_t queued() const { return flags.size() - head; }

    // Drop what has been sent once it is most of the queue (keeps memory flat
    // over long runs without moving the queue on every beat).
    void compact() {
        if (head < (1u << 20) || head * 2 < flags.size() || loaded) return;
        data.erase(data.begin(), data.begin() + head * BEAT_WORDS);
        flags.erase(flags.begin(), flags.begin() + head);
        idle.erase(idle.begin(), idle.begin() + head);
        head = 0;
    }

    bool valid() const { return loaded && wait == 0; }
};

// A sink that takes every beat, or a seeded random share of the clocks.
struct Sink {
    bool random = false;
    uint64_t threshold = 0;        // ready when the top 32 random bits are below it
    uint64_t state = 0;            // splitmix64
    bool record = true;
    std::vector<uint8_t> data, flags;
    size_t taken = 0;              // beats already drained
    StreamChecker check;

    bool next_ready() {
        if (!random) return true;
        uint64_t z = (state += 0x9E3779B97F4A7C15ull);
        z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
        z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
        z ^= z >> 31;
        return (z >> 32) < threshold;
    }
};

// The AXI4-Lite master's one outstanding transaction. bready and rready
// stay high: the master takes a response as soon as it comes. A transaction
// that timed out after its address (and data) were taken still gets its
// response later: `stale_*` counts those, and they are discarded as they
// come, so that none is taken for a later transaction's.
struct AxiLite {
    enum Op { IDLE, WRITE, READ } op = IDLE;
    bool aw = false, w = false, ar = false, done = false;
    uint32_t addr = 0, wdata = 0, strb = 0, rdata = 0;
    int resp = 0;
    uint32_t stale_b = 0, stale_r = 0;

    // A new transaction; the stale counts survive it.
    void start(Op o, uint32_t a) {
        uint32_t sb = stale_b, sr = stale_r;
        *this = AxiLite();
        stale_b = sb;
        stale_r = sr;
        op = o;
        addr = a;
    }
    bool active() const { return op != IDLE || stale_b || stale_r; }
};

}  // namespace

struct mh {
    VerilatedContext *ctx = nullptr;
    Vmosse_tracker *top = nullptr;
    uint64_t cycles = 0;
    uint64_t busy_ns = 0;          // wall time spent clocking the model
    Source src;
    Sink sink;
    AxiLite axil;

    void tick();
    void drive_source();
    void drive_axil();
    void sample_axil();
};

// Loads the next beat when none is presented, and drives the video inputs.
// A beat's idle clocks count from the previous beat's transfer, clocks with
// an empty queue included: the blanking after a frame is the idle count of
// the next frame's first beat, and a frame queued late (after its blanking
// has passed) starts at once, as the HDL bench's source does.
void mh::drive_source() {
    Source &s = src;
    if (!s.loaded && s.head < s.flags.size()) {
        s.cur = s.head++;
        s.loaded = true;
        uint64_t gone = s.any_sent ? cycles - s.last_sent : UINT64_MAX;
        s.wait = s.idle[s.cur] > gone ? uint32_t(s.idle[s.cur] - gone) : 0;
        const uint32_t *d = &s.data[s.cur * BEAT_WORDS];
        for (int i = 0; i < BEAT_WORDS; ++i) top->s_axis_video_tdata[i] = d[i];
        top->s_axis_video_tuser = s.flags[s.cur] & 1;
        top->s_axis_video_tlast = (s.flags[s.cur] >> 1) & 1;
    }
    top->s_axis_video_tvalid = s.valid();
}

void mh::drive_axil() {
    top->s_axi_ctrl_awvalid = axil.aw;
    top->s_axi_ctrl_wvalid = axil.w;
    top->s_axi_ctrl_arvalid = axil.ar;
    top->s_axi_ctrl_awaddr = axil.addr;
    top->s_axi_ctrl_araddr = axil.addr;
    top->s_axi_ctrl_wdata = axil.wdata;
    top->s_axi_ctrl_wstrb = axil.strb;
    top->s_axi_ctrl_bready = 1;
    top->s_axi_ctrl_rready = 1;
}

// The AXI4-Lite handshakes of this clock (before the edge).
void mh::sample_axil() {
    AxiLite &m = axil;
    if (m.aw && top->s_axi_ctrl_awready) m.aw = false;
    if (m.w && top->s_axi_ctrl_wready) m.w = false;
    if (m.ar && top->s_axi_ctrl_arready) m.ar = false;
    if (top->s_axi_ctrl_bvalid) {
        if (m.stale_b) {
            --m.stale_b;
        } else if (m.op == AxiLite::WRITE) {
            m.resp = top->s_axi_ctrl_bresp;
            m.done = true;
        }
    }
    if (top->s_axi_ctrl_rvalid) {
        if (m.stale_r) {
            --m.stale_r;
        } else if (m.op == AxiLite::READ) {
            m.resp = top->s_axi_ctrl_rresp;
            m.rdata = top->s_axi_ctrl_rdata;
            m.done = true;
        }
    }
}

void mh::tick() {
    Vmosse_tracker *t = top;
    // -- aclk low: this clock's inputs
    t->aclk = 0;
    t->bram_patch_clk = 0;
    t->bram_coef_clk = 0;
    drive_source();
    bool ready = sink.next_ready();
    t->m_axis_video_tready = ready;
    bool axil_on = axil.active();
    if (axil_on) drive_axil();
    t->eval();
    // -- what the edge takes
    bool s_hs = src.valid() && t->s_axis_video_tready;
    if (src.valid() && !s_hs) ++src.stalls;
    const uint32_t *m_data = t->m_axis_video_tdata.data();
    uint8_t m_flags = (t->m_axis_video_tuser & 1) | ((t->m_axis_video_tlast & 1) << 1);
    if (sink.check.clock(t->m_axis_video_tvalid, ready, m_data, m_flags) && sink.record) {
        const uint8_t *b = reinterpret_cast<const uint8_t *>(m_data);
        sink.data.insert(sink.data.end(), b, b + BEAT_BYTES);   // little-endian host
        sink.flags.push_back(m_flags);
    }
    if (axil_on) sample_axil();
    // -- the rising edge (the BRAM ports' clocks are aclk here)
    t->aclk = 1;
    t->bram_patch_clk = 1;
    t->bram_coef_clk = 1;
    t->eval();
    ++cycles;
    if (src.loaded && src.wait > 0) {
        --src.wait;
    } else if (s_hs) {
        src.loaded = false;
        src.any_sent = true;
        src.last_sent = cycles;
        ++src.beats;
        if (src.flags[src.cur] & 1) {
            ++src.frames;
            src.sof_cycles.push_back(cycles);
        }
    }
}

namespace {

// Times a clocking loop into busy_ns (the harness's own speed, without Python).
struct BusyTimer {
    mh *h;
    std::chrono::steady_clock::time_point t0 = std::chrono::steady_clock::now();
    explicit BusyTimer(mh *hh) : h(hh) {}
    ~BusyTimer() {
        h->busy_ns += std::chrono::duration_cast<std::chrono::nanoseconds>(
                          std::chrono::steady_clock::now() - t0).count();
    }
};

const char *const COUNTER_NAMES[] = {
    "cycles", "frames_in", "frames_out", "beats_in", "beats_out", "stalls", "sink_errors",
    "stream_errors", "source_queued", "sink_pending", "busy_ns",
};
constexpr int N_COUNTERS = sizeof COUNTER_NAMES / sizeof COUNTER_NAMES[0];

bool stop_now(mh *h, uint32_t mask, uint64_t frames_target) {
    if ((mask & MH_STOP_IRQ) && h->top->irq) return true;
    if ((mask & MH_STOP_FRAMES_OUT) && h->sink.check.frames >= frames_target) return true;
    if ((mask & MH_STOP_SOURCE_LOW) && h->src.queued() == 0) return true;
    return false;
}

int bram_abits(int port) {
    return port == MH_PORT_PATCH ? MH_PATCH_ABITS : MH_COEF_ABITS;
}

int check_addrs(int port, const uint32_t *addrs, uint64_t n) {
    if (port != MH_PORT_PATCH && port != MH_PORT_COEF) return MH_EPORT;
    if (addrs == nullptr) return MH_EARG;
    const uint64_t aperture = 1ull << bram_abits(port);
    for (uint64_t i = 0; i < n; ++i)
        if (addrs[i] % 4 != 0 || addrs[i] >= aperture) return MH_EADDR;
    return MH_OK;
}

// Drives one clock of a BRAM port: en, we, addr, din (then idle again).
void bram_drive(mh *h, int port, bool en, uint32_t we, uint32_t addr, uint32_t din) {
    Vmosse_tracker *t = h->top;
    if (port == MH_PORT_PATCH) {
        t->bram_patch_en = en;
        t->bram_patch_we = we;
        t->bram_patch_addr = addr;
        t->bram_patch_din = din;
    } else {
        t->bram_coef_en = en;
        t->bram_coef_we = we;
        t->bram_coef_addr = addr;
        t->bram_coef_din = din;
    }
}

// Clocks until the outstanding transaction's response; returns its code, or
// MH_TIMEOUT. Either way the master is idle afterwards: a transaction that
// timed out is abandoned (the bench has failed anyway), its response, if
// its request was taken, discarded when it comes.
int axil_run(mh *h, uint64_t timeout, uint32_t *rdata) {
    AxiLite &m = h->axil;
    {
        BusyTimer timer(h);
        for (uint64_t n = 0; n < timeout && !m.done; ++n) h->tick();
    }
    int rc = m.done ? m.resp : MH_TIMEOUT;
    if (rdata != nullptr) *rdata = m.rdata;
    if (!m.done && m.op == AxiLite::WRITE && !m.aw && !m.w) ++m.stale_b;
    if (!m.done && m.op == AxiLite::READ && !m.ar) ++m.stale_r;
    m.start(AxiLite::IDLE, 0);
    h->drive_axil();
    return rc;
}

}  // namespace

extern "C" {

int mh_abi_version(void) { return MH_ABI_VERSION; }

mh_t *mh_create(void) {
    mh_t *h = new mh();
    h->ctx = new VerilatedContext();
    h->top = new Vmosse_tracker(h->ctx, "top");
    Vmosse_tracker *t = h->top;
    t->aresetn = 0;
    t->s_axis_video_tvalid = 0;
    t->m_axis_video_tready = 1;
    h->drive_axil();
    bram_drive(h, MH_PORT_PATCH, false, 0, 0, 0);
    bram_drive(h, MH_PORT_COEF, false, 0, 0, 0);
    t->bram_patch_rst = 0;
    t->bram_coef_rst = 0;
    t->aclk = 0;
    t->eval();   // initial blocks: the power-up values
    return h;
}

void mh_free(mh_t *h) {
    if (h == nullptr) return;
    h->top->final();
    delete h->top;
    delete h->ctx;
    delete h;
}

int mh_counter_count(void) { return N_COUNTERS; }

const char *mh_counter_name(int i) {
    return (i >= 0 && i < N_COUNTERS) ? COUNTER_NAMES[i] : nullptr;
}

int mh_counters(mh_t *h, uint64_t *out, int n) {
    if (h == nullptr) return MH_EHANDLE;
    if (out == nullptr || n < 0) return MH_EARG;
    const uint64_t v[N_COUNTERS] = {
        h->cycles, h->src.frames, h->sink.check.frames, h->src.beats, h->sink.check.beats,
        h->src.stalls, h->sink.check.framing_errors, h->sink.check.rule_errors,
        h->src.queued(), h->sink.flags.size() - h->sink.taken,
        h->busy_ns,
    };
    int k = n < N_COUNTERS ? n : N_COUNTERS;
    for (int i = 0; i < k; ++i) out[i] = v[i];
    return k;
}

int mh_set_reset(mh_t *h, int aresetn) {
    if (h == nullptr) return MH_EHANDLE;
    if (aresetn != 0 && aresetn != 1) return MH_EARG;
    h->top->aresetn = aresetn;
    return MH_OK;
}

int mh_irq(mh_t *h) {
    if (h == nullptr) return MH_EHANDLE;
    return h->top->irq & 1;
}

int64_t mh_step(mh_t *h, uint64_t n) {
    if (h == nullptr) return MH_EHANDLE;
    BusyTimer timer(h);
    for (uint64_t i = 0; i < n; ++i) h->tick();
    h->src.compact();
    return static_cast<int64_t>(n);
}

int64_t mh_run(mh_t *h, uint64_t max_clocks, uint32_t stop_mask, uint64_t frames_out_target) {
    if (h == nullptr) return MH_EHANDLE;
    if (stop_mask & ~(MH_STOP_IRQ | MH_STOP_FRAMES_OUT | MH_STOP_SOURCE_LOW)) return MH_EARG;
    BusyTimer timer(h);
    uint64_t n = 0;
    while (n < max_clocks && !stop_now(h, stop_mask, frames_out_target)) {
        h->tick();
        ++n;
    }
    h->src.compact();
    return static_cast<int64_t>(n);
}

int64_t mh_run_until_irq(mh_t *h, uint64_t max_clocks) {
    if (h == nullptr) return MH_EHANDLE;
    int64_t n = mh_run(h, max_clocks, MH_STOP_IRQ, 0);
    return h->top->irq ? n : MH_TIMEOUT;
}

int mh_source_push(mh_t *h, const uint8_t *data, const uint8_t *flags, const uint32_t *idle,
                   uint64_t n) {
    if (h == nullptr) return MH_EHANDLE;
    if (n > 0 && (data == nullptr || flags == nullptr || idle == nullptr)) return MH_EARG;
    for (uint64_t i = 0; i < n; ++i)
        if (flags[i] > 3) return MH_EARG;
    Source &s = h->src;
    size_t base = s.data.size();
    s.data.resize(base + n * BEAT_WORDS);
    for (uint64_t i = 0; i < n; ++i) {
        // byte 0 is tdata[95:88]: word 2 holds bytes 0..3, most significant first
        const uint8_t *b = data + i * BEAT_BYTES;
        for (int w = 0; w < BEAT_WORDS; ++w) {
            const uint8_t *p = b + 4 * (BEAT_WORDS - 1 - w);
            s.data[base + i * BEAT_WORDS + w] = (uint32_t(p[0]) << 24) | (uint32_t(p[1]) << 16) |
                                                (uint32_t(p[2]) << 8) | uint32_t(p[3]);
        }
    }
    s.flags.insert(s.flags.end(), flags, flags + n);
    s.idle.insert(s.idle.end(), idle, idle + n);
    return MH_OK;
}

int64_t mh_sof_cycles(mh_t *h, uint64_t *out, uint64_t max) {
    if (h == nullptr) return MH_EHANDLE;
    if (max > 0 && out == nullptr) return MH_EARG;
    const std::vector<uint64_t> &v = h->src.sof_cycles;
    for (uint64_t i = 0; i < max && i < v.size(); ++i) out[i] = v[i];
    return static_cast<int64_t>(v.size());
}

int mh_sink_config(mh_t *h, uint32_t width_beats, uint32_t height) {
    if (h == nullptr) return MH_EHANDLE;
    if ((width_beats == 0) != (height == 0)) return MH_EARG;
    h->sink.check.configure(width_beats, height);
    return MH_OK;
}

int mh_sink_ready(mh_t *h, double probability, uint64_t seed) {
    if (h == nullptr) return MH_EHANDLE;
    if (!(probability > 0.0 && probability <= 1.0)) return MH_EARG;
    h->sink.random = probability < 1.0;
    h->sink.threshold = static_cast<uint64_t>(probability * 4294967296.0);
    h->sink.state = seed;
    return MH_OK;
}

int mh_sink_record(mh_t *h, int on) {
    if (h == nullptr) return MH_EHANDLE;
    if (on != 0 && on != 1) return MH_EARG;
    h->sink.record = on;
    return MH_OK;
}

int64_t mh_sink_available(mh_t *h) {
    if (h == nullptr) return MH_EHANDLE;
    return static_cast<int64_t>(h->sink.flags.size() - h->sink.taken);
}

int64_t mh_sink_take(mh_t *h, uint8_t *data, uint8_t *flags, uint64_t max) {
    if (h == nullptr) return MH_EHANDLE;
    if (max > 0 && (data == nullptr || flags == nullptr)) return MH_EARG;
    Sink &s = h->sink;
    uint64_t n = s.flags.size() - s.taken;
    if (n > max) n = max;
    std::memcpy(data, s.data.data() + s.taken * BEAT_BYTES, n * BEAT_BYTES);
    std::memcpy(flags, s.flags.data() + s.taken, n);
    s.taken += n;
    if (s.taken == s.flags.size()) {   // all drained: reuse the buffers from the start
        s.data.clear();
        s.flags.clear();
        s.taken = 0;
    }
    return static_cast<int64_t>(n);
}

int mh_axil_write(mh_t *h, uint32_t addr, uint32_t data, uint32_t strb, uint64_t timeout) {
    if (h == nullptr) return MH_EHANDLE;
    if (addr >= (1u << MH_CTRL_ABITS) || addr % 4 != 0 || strb > 0xF) return MH_EARG;
    AxiLite &m = h->axil;
    m.start(AxiLite::WRITE, addr);
    m.aw = m.w = true;
    m.wdata = data;
    m.strb = strb;
    return axil_run(h, timeout, nullptr);
}

int mh_axil_read(mh_t *h, uint32_t addr, uint32_t *data, uint64_t timeout) {
    if (h == nullptr) return MH_EHANDLE;
    if (addr >= (1u << MH_CTRL_ABITS) || addr % 4 != 0 || data == nullptr) return MH_EARG;
    AxiLite &m = h->axil;
    m.start(AxiLite::READ, addr);
    m.ar = true;
    return axil_run(h, timeout, data);
}

int64_t mh_bram_aperture(mh_t *h, int port) {
    if (h == nullptr) return MH_EHANDLE;
    if (port != MH_PORT_PATCH && port != MH_PORT_COEF) return MH_EPORT;
    return int64_t(1) << bram_abits(port);
}

int mh_bram_write(mh_t *h, int port, const uint32_t *addrs, const uint32_t *words,
                  const uint8_t *strbs, uint64_t n) {
    if (h == nullptr) return MH_EHANDLE;
    int rc = check_addrs(port, addrs, n);
    if (rc != MH_OK) return rc;
    if (n > 0 && words == nullptr) return MH_EARG;
    for (uint64_t i = 0; strbs != nullptr && i < n; ++i)
        if (strbs[i] > 0xF) return MH_EARG;
    BusyTimer timer(h);
    for (uint64_t i = 0; i < n; ++i) {
        bram_drive(h, port, true, strbs ? strbs[i] : 0xF, addrs[i], words[i]);
        h->tick();
    }
    bram_drive(h, port, false, 0, 0, 0);
    return MH_OK;
}

int mh_bram_read(mh_t *h, int port, const uint32_t *addrs, uint32_t *words, uint64_t n) {
    if (h == nullptr) return MH_EHANDLE;
    int rc = check_addrs(port, addrs, n);
    if (rc != MH_OK) return rc;
    if (n > 0 && words == nullptr) return MH_EARG;
    BusyTimer timer(h);
    for (uint64_t i = 0; i < n; ++i) {
        bram_drive(h, port, true, 0, addrs[i], 0);
        h->tick();
        // read latency 1: the word of the address of this clock, after its edge
        words[i] = port == MH_PORT_PATCH ? h->top->bram_patch_dout : h->top->bram_coef_dout;
    }
    bram_drive(h, port, false, 0, 0, 0);
    return MH_OK;
}

int mh_bram_write1(mh_t *h, int port, uint32_t addr, uint32_t word, uint32_t strb) {
    uint8_t s = strb > 0xF ? 0xFF : uint8_t(strb);
    return mh_bram_write(h, port, &addr, &word, &s, 1);
}

int64_t mh_bram_read1(mh_t *h, int port, uint32_t addr) {
    uint32_t word = 0;
    int rc = mh_bram_read(h, port, &addr, &word, 1);
    return rc == MH_OK ? int64_t(word) : int64_t(rc);
}

int mh_check_sequence(const uint8_t *valid, const uint8_t *ready, const uint8_t *data,
                      const uint8_t *flags, uint64_t n, uint32_t width_beats, uint32_t height,
                      uint64_t *out) {
    if (out == nullptr || (n > 0 && (!valid || !ready || !data || !flags))) return MH_EARG;
    if ((width_beats == 0) != (height == 0)) return MH_EARG;
    StreamChecker c;
    c.configure(width_beats, height);
    for (uint64_t i = 0; i < n; ++i) {
        uint32_t words[BEAT_WORDS];
        std::memcpy(words, data + i * BEAT_BYTES, BEAT_BYTES);
        c.clock(valid[i] != 0, ready[i] != 0, words, flags[i]);
    }
    out[0] = c.rule_errors;
    out[1] = c.framing_errors;
    out[2] = c.beats;
    out[3] = c.frames;
    return MH_OK;
}

}  // extern "C"
