// SPDX-License-Identifier: BSD-2-Clause
// Techmap rules for rtl/flow/build.py: every operand width written out explicitly.
// Each rule maps a cell to the same cell type (_TECHMAP_PLACEHOLDER_ takes the type of
// the cell it replaces) with equal operand widths, extending or truncating an operand
// as Yosys (and Amaranth) define it; _TECHMAP_FAIL_ stops the recursion once the widths
// agree. Zero-width operands read as zero.

// A resized to OW bits: truncated, or sign- (S) or zero-extended. IW may be 0.
module _mosse_resize (A, Y);
  parameter S = 0;
  parameter IW = 1;
  parameter OW = 1;
  input [(IW > 0 ? IW : 1)-1:0] A;
  output [OW-1:0] Y;
  generate
    if (IW == 0) assign Y = 0;
    else if (IW >= OW) assign Y = A[OW-1:0];
    else if (S) assign Y = {{(OW-IW){A[IW-1]}}, A};
    else assign Y = {{(OW-IW){1'b0}}, A};
  endgenerate
endmodule

(* techmap_celltype = "$add $sub" *)
module _mosse_widen_arith (A, B, Y);
  parameter A_SIGNED = 0;
  parameter B_SIGNED = 0;
  parameter A_WIDTH = 1;
  parameter B_WIDTH = 1;
  parameter Y_WIDTH = 1;
  parameter _TECHMAP_CELLTYPE_ = "";
  input [(A_WIDTH > 0 ? A_WIDTH : 1)-1:0] A;
  input [(B_WIDTH > 0 ? B_WIDTH : 1)-1:0] B;
  output [Y_WIDTH-1:0] Y;
  wire _TECHMAP_FAIL_ = A_WIDTH == Y_WIDTH && B_WIDTH == Y_WIDTH;
  localparam S = A_SIGNED && B_SIGNED;
  wire [Y_WIDTH-1:0] AA;
  wire [Y_WIDTH-1:0] BB;
  _mosse_resize #(.S(S), .IW(A_WIDTH), .OW(Y_WIDTH)) ra (.A(A), .Y(AA));
  _mosse_resize #(.S(S), .IW(B_WIDTH), .OW(Y_WIDTH)) rb (.A(B), .Y(BB));
  // the low Y_WIDTH bits of a sum or difference depend only on the operands' low bits
  (* techmap_chtype = _TECHMAP_CELLTYPE_ *)
  _TECHMAP_PLACEHOLDER_ #(.A_SIGNED(0), .B_SIGNED(0), .A_WIDTH(Y_WIDTH), .B_WIDTH(Y_WIDTH),
                          .Y_WIDTH(Y_WIDTH))
    _TECHMAP_REPLACE_ (.A(AA), .B(BB), .Y(Y));
endmodule

(* techmap_celltype = "$eq $ne $lt $le $gt $ge" *)
module _mosse_widen_cmp (A, B, Y);
  parameter A_SIGNED = 0;
  parameter B_SIGNED = 0;
  parameter A_WIDTH = 1;
  parameter B_WIDTH = 1;
  parameter Y_WIDTH = 1;
  parameter _TECHMAP_CELLTYPE_ = "";
  input [(A_WIDTH > 0 ? A_WIDTH : 1)-1:0] A;
  input [(B_WIDTH > 0 ? B_WIDTH : 1)-1:0] B;
  output [Y_WIDTH-1:0] Y;
  wire _TECHMAP_FAIL_ = (A_WIDTH == B_WIDTH && Y_WIDTH == 1) || (A_WIDTH == 0 && B_WIDTH == 0);
  localparam S = A_SIGNED && B_SIGNED;
  localparam W = A_WIDTH > B_WIDTH ? A_WIDTH : B_WIDTH;
  wire [W-1:0] AA;
  wire [W-1:0] BB;
  wire R;
  _mosse_resize #(.S(S), .IW(A_WIDTH), .OW(W)) ra (.A(A), .Y(AA));
  _mosse_resize #(.S(S), .IW(B_WIDTH), .OW(W)) rb (.A(B), .Y(BB));
  _mosse_resize #(.S(0), .IW(1), .OW(Y_WIDTH)) ry (.A(R), .Y(Y));
  (* techmap_chtype = _TECHMAP_CELLTYPE_ *)
  _TECHMAP_PLACEHOLDER_ #(.A_SIGNED(S), .B_SIGNED(S), .A_WIDTH(W), .B_WIDTH(W), .Y_WIDTH(1))
    _TECHMAP_REPLACE_ (.A(AA), .B(BB), .Y(R));
endmodule

(* techmap_celltype = "$logic_not" *)
module _mosse_widen_lnot (A, Y);
  parameter A_SIGNED = 0;
  parameter A_WIDTH = 1;
  parameter Y_WIDTH = 1;
  input [(A_WIDTH > 0 ? A_WIDTH : 1)-1:0] A;
  output [Y_WIDTH-1:0] Y;
  wire _TECHMAP_FAIL_ = (A_WIDTH == 1 && Y_WIDTH == 1) || A_WIDTH == 0;
  wire R;
  _mosse_resize #(.S(0), .IW(1), .OW(Y_WIDTH)) ry (.A(R), .Y(Y));
  \$eq #(.A_SIGNED(0), .B_SIGNED(0), .A_WIDTH(A_WIDTH), .B_WIDTH(A_WIDTH), .Y_WIDTH(1))
    _TECHMAP_REPLACE_ (.A(A), .B({A_WIDTH{1'b0}}), .Y(R));
endmodule

(* techmap_celltype = "$shl $shr $sshl $sshr $shift" *)
module _mosse_widen_shift (A, B, Y);
  parameter A_SIGNED = 0;
  parameter B_SIGNED = 0;
  parameter A_WIDTH = 1;
  parameter B_WIDTH = 1;
  parameter Y_WIDTH = 1;
  parameter _TECHMAP_CELLTYPE_ = "";
  input [(A_WIDTH > 0 ? A_WIDTH : 1)-1:0] A;
  input [(B_WIDTH > 0 ? B_WIDTH : 1)-1:0] B;
  output [Y_WIDTH-1:0] Y;
  wire _TECHMAP_FAIL_ = A_WIDTH == Y_WIDTH;
  // shift at the wider of the two widths, then keep the low Y_WIDTH bits
  localparam W = A_WIDTH > Y_WIDTH ? A_WIDTH : Y_WIDTH;
  wire [W-1:0] AA;
  wire [W-1:0] T;
  _mosse_resize #(.S(A_SIGNED), .IW(A_WIDTH), .OW(W)) ra (.A(A), .Y(AA));
  _mosse_resize #(.S(0), .IW(W), .OW(Y_WIDTH)) ry (.A(T), .Y(Y));
  (* techmap_chtype = _TECHMAP_CELLTYPE_ *)
  _TECHMAP_PLACEHOLDER_ #(.A_SIGNED(A_SIGNED), .B_SIGNED(B_SIGNED), .A_WIDTH(W),
                          .B_WIDTH(B_WIDTH), .Y_WIDTH(W))
    _TECHMAP_REPLACE_ (.A(AA), .B(B), .Y(T));
endmodule
