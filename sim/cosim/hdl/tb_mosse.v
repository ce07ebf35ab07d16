// SPDX-License-Identifier: BSD-2-Clause
// System test bench around mosse_tracker: an HDL clock and an HDL video
// source/sink, so that 4K frames stream without Python on every clock.
//
// Video source: frame n is read from file "in_<n>.bin" (beats of 12 bytes,
// most significant byte first, i.e. tdata[95:88] first) and sent at
// PIXELS_PER_CLOCK pixels per clock with CTA-861 blanking: every line is
// H_TOTAL/PIXELS_PER_CLOCK clocks, of which WIDTH/PIXELS_PER_CLOCK carry
// tvalid; every frame is V_TOTAL lines, of which HEIGHT carry pixels.
// Before frame n the bench raises need_frame and waits for
// frame_ready (Python writes the file meanwhile, in zero simulated time).
// With m_axis tready always high the source never waits for s tready;
// stalls counts the clocks where tvalid was high and tready low.
//
// Video sink: every output beat goes to "out_<n>.bin" (same format); it
// also checks the framing (tuser on the first beat of a frame, tlast on the
// last beat of every line) and counts violations in sink_errors.
//
// The AXI4-Lite and BRAM ports are wired to top-level nets for cocotb.
`timescale 1ns/1ps
//
// The frame size, the raster and the clock come from rtl/spec/timing.py
// (bench_parameters) as Verilog parameters: the zero defaults stop the bench.
module tb_mosse #(
    parameter WIDTH = 0, parameter HEIGHT = 0,
    parameter H_TOTAL = 0, parameter V_TOTAL = 0,
    parameter PIXELS_PER_CLOCK = 0,
    parameter real HALF_PERIOD = 0.0
) (
    // AXI4-Lite control, driven by cocotb
    input  wire [11:0] s_axi_ctrl_awaddr, input wire s_axi_ctrl_awvalid, output wire s_axi_ctrl_awready,
    input  wire [31:0] s_axi_ctrl_wdata, input wire [3:0] s_axi_ctrl_wstrb, input wire s_axi_ctrl_wvalid,
    output wire s_axi_ctrl_wready, output wire [1:0] s_axi_ctrl_bresp, output wire s_axi_ctrl_bvalid,
    input  wire s_axi_ctrl_bready,
    input  wire [11:0] s_axi_ctrl_araddr, input wire s_axi_ctrl_arvalid, output wire s_axi_ctrl_arready,
    output wire [31:0] s_axi_ctrl_rdata, output wire [1:0] s_axi_ctrl_rresp, output wire s_axi_ctrl_rvalid,
    input  wire s_axi_ctrl_rready,
    // BRAM ports, driven by the emulated AXI BRAM Controllers in cocotb
    input  wire [13:0] bram_patch_addr, input wire [31:0] bram_patch_din, output wire [31:0] bram_patch_dout,
    input  wire bram_patch_en, input wire [3:0] bram_patch_we, input wire bram_patch_rst,
    input  wire [17:0] bram_coef_addr, input wire [31:0] bram_coef_din, output wire [31:0] bram_coef_dout,
    input  wire bram_coef_en, input wire [3:0] bram_coef_we, input wire bram_coef_rst,
    output wire irq,
    // AXI4-Lite between cocotb's master and the emulated BRAM controller (patch)
    input wire [13:0] s_axi_patch_awaddr, input wire s_axi_patch_awvalid, input wire s_axi_patch_awready,
    input wire [31:0] s_axi_patch_wdata, input wire [3:0] s_axi_patch_wstrb, input wire s_axi_patch_wvalid,
    input wire s_axi_patch_wready, input wire [1:0] s_axi_patch_bresp, input wire s_axi_patch_bvalid,
    input wire s_axi_patch_bready, input wire [13:0] s_axi_patch_araddr, input wire s_axi_patch_arvalid,
    input wire s_axi_patch_arready, input wire [31:0] s_axi_patch_rdata, input wire [1:0] s_axi_patch_rresp,
    input wire s_axi_patch_rvalid, input wire s_axi_patch_rready,
    // AXI4-Lite between cocotb's master and the emulated BRAM controller (coef)
    input wire [17:0] s_axi_coef_awaddr, input wire s_axi_coef_awvalid, input wire s_axi_coef_awready,
    input wire [31:0] s_axi_coef_wdata, input wire [3:0] s_axi_coef_wstrb, input wire s_axi_coef_wvalid,
    input wire s_axi_coef_wready, input wire [1:0] s_axi_coef_bresp, input wire s_axi_coef_bvalid,
    input wire s_axi_coef_bready, input wire [17:0] s_axi_coef_araddr, input wire s_axi_coef_arvalid,
    input wire s_axi_coef_arready, input wire [31:0] s_axi_coef_rdata, input wire [1:0] s_axi_coef_rresp,
    input wire s_axi_coef_rvalid, input wire s_axi_coef_rready,
    // bench control
    input  wire aresetn,
    input  wire frame_ready,
    input  wire sink_ready,
    output reg  need_frame = 1'b0,
    output reg  out_done = 1'b0,
    output reg  [31:0] frames_in = 0,
    output reg  [31:0] frames_out = 0,
    output reg  [31:0] stalls = 0,
    output reg  [31:0] sink_errors = 0,
    output reg  [63:0] cycles = 0,
    // the cycles of the last two start-of-frame transfers (and the input
    // file each began), and of the last rise of irq
    output reg  [63:0] sof_cycle = 0, output reg [63:0] sof_cycle_prev = 0,
    output reg  [31:0] sof_file = 0, output reg [31:0] sof_file_prev = 0,
    output reg  [63:0] irq_rise_cycle = 0,
    output reg  aclk = 1'b0,
    // the clock of cocotb's AXI masters and BRAM controllers: aclk while
    // ps_active, still otherwise, so that Python sleeps while video streams
    input  wire ps_active,
    output wire ps_clk
);
    assign ps_clk = aclk & ps_active;
    localparam PPC = PIXELS_PER_CLOCK > 0 ? PIXELS_PER_CLOCK : 1;
    localparam BEATS = WIDTH / PPC;
    localparam LINE = H_TOTAL / PPC;

    initial begin
        // 24-bit pixels fill the 96-bit tdata
        if (WIDTH <= 0 || HEIGHT <= 0 || H_TOTAL < WIDTH || V_TOTAL < HEIGHT
                || PIXELS_PER_CLOCK * 24 != 96 || HALF_PERIOD <= 0.0) begin
            $display("tb_mosse: bad or missing parameters (pass rtl/spec/timing.py bench_parameters)");
            $finish;
        end
        forever #(HALF_PERIOD) aclk = ~aclk;
    end
    always @(posedge aclk) cycles <= cycles + 1;

    reg  [95:0] s_tdata = 0;
    reg         s_tvalid = 0, s_tuser = 0, s_tlast = 0;
    wire        s_tready;
    wire [95:0] m_tdata;
    wire        m_tvalid, m_tuser, m_tlast;
    reg irq_q = 1'b0;
    always @(posedge aclk) begin
        irq_q <= irq;
        if (irq && !irq_q) irq_rise_cycle <= cycles - 1;   // irq rose at the edge before
        if (s_tvalid && s_tready && s_tuser) begin
            sof_cycle <= cycles; sof_cycle_prev <= sof_cycle;
            sof_file <= frames_in; sof_file_prev <= sof_file;
        end
    end

    mosse_tracker dut (
        .aclk(aclk), .aresetn(aresetn),
        .s_axis_video_tdata(s_tdata), .s_axis_video_tvalid(s_tvalid), .s_axis_video_tready(s_tready),
        .s_axis_video_tuser(s_tuser), .s_axis_video_tlast(s_tlast),
        .m_axis_video_tdata(m_tdata), .m_axis_video_tvalid(m_tvalid), .m_axis_video_tready(sink_ready),
        .m_axis_video_tuser(m_tuser), .m_axis_video_tlast(m_tlast),
        .s_axi_ctrl_awaddr(s_axi_ctrl_awaddr), .s_axi_ctrl_awvalid(s_axi_ctrl_awvalid),
        .s_axi_ctrl_awready(s_axi_ctrl_awready), .s_axi_ctrl_wdata(s_axi_ctrl_wdata),
        .s_axi_ctrl_wstrb(s_axi_ctrl_wstrb), .s_axi_ctrl_wvalid(s_axi_ctrl_wvalid),
        .s_axi_ctrl_wready(s_axi_ctrl_wready), .s_axi_ctrl_bresp(s_axi_ctrl_bresp),
        .s_axi_ctrl_bvalid(s_axi_ctrl_bvalid), .s_axi_ctrl_bready(s_axi_ctrl_bready),
        .s_axi_ctrl_araddr(s_axi_ctrl_araddr), .s_axi_ctrl_arvalid(s_axi_ctrl_arvalid),
        .s_axi_ctrl_arready(s_axi_ctrl_arready), .s_axi_ctrl_rdata(s_axi_ctrl_rdata),
        .s_axi_ctrl_rresp(s_axi_ctrl_rresp), .s_axi_ctrl_rvalid(s_axi_ctrl_rvalid),
        .s_axi_ctrl_rready(s_axi_ctrl_rready),
        .bram_patch_addr(bram_patch_addr), .bram_patch_clk(aclk), .bram_patch_din(bram_patch_din),
        .bram_patch_dout(bram_patch_dout), .bram_patch_en(bram_patch_en), .bram_patch_we(bram_patch_we),
        .bram_patch_rst(bram_patch_rst),
        .bram_coef_addr(bram_coef_addr), .bram_coef_clk(aclk), .bram_coef_din(bram_coef_din),
        .bram_coef_dout(bram_coef_dout), .bram_coef_en(bram_coef_en), .bram_coef_we(bram_coef_we),
        .bram_coef_rst(bram_coef_rst),
        .irq(irq)
    );

    // ---------------------------------------------------------------- source
    integer fin, x, y, r;
    reg [1023:0] fname;
    initial begin
        @(posedge aresetn);
        forever begin
            need_frame <= 1'b1;
            @(posedge aclk);
            while (!frame_ready) @(posedge aclk);
            need_frame <= 1'b0;
            $sformat(fname, "in_%0d.bin", frames_in);
            fin = $fopen(fname, "rb");
            if (fin == 0) begin
                $display("tb_mosse: cannot open %0s", fname);
                $finish;
            end
            for (y = 0; y < V_TOTAL; y = y + 1) begin
                for (x = 0; x < LINE; x = x + 1) begin
                    if (y < HEIGHT && x < BEATS) begin
                        r = $fread(s_tdata, fin);
                        s_tvalid <= 1'b1;
                        s_tuser <= (x == 0 && y == 0);
                        s_tlast <= (x == BEATS - 1);
                        @(posedge aclk);
                        while (!s_tready) begin
                            stalls <= stalls + 1;
                            @(posedge aclk);
                        end
                        s_tvalid <= 1'b0;
                    end else begin
                        s_tvalid <= 1'b0;
                        s_tuser <= 1'b0;
                        s_tlast <= 1'b0;
                        @(posedge aclk);
                    end
                end
            end
            $fclose(fin);
            frames_in <= frames_in + 1;
        end
    end

    // ------------------------------------------------------------------ sink
    integer fout = 0, ox = 0, oy = 0;
    reg [1023:0] oname;
    always @(posedge aclk) begin
        out_done <= 1'b0;
        if (m_tvalid && sink_ready) begin
            if (ox == 0 && oy == 0) begin
                if (!m_tuser) sink_errors <= sink_errors + 1;
                $sformat(oname, "out_%0d.bin", frames_out);
                fout = $fopen(oname, "wb");
            end else if (m_tuser) begin
                sink_errors <= sink_errors + 1;
            end
            $fwrite(fout, "%u", m_tdata);
            if (m_tlast != (ox == BEATS - 1)) sink_errors <= sink_errors + 1;
            if (ox == BEATS - 1) begin
                ox = 0;
                if (oy == HEIGHT - 1) begin
                    oy = 0;
                    $fclose(fout);
                    frames_out <= frames_out + 1;
                    out_done <= 1'b1;
                end else begin
                    oy = oy + 1;
                end
            end else begin
                ox = ox + 1;
            end
        end
    end
endmodule
