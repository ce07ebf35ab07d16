// Techmap rules for rtl/build.py: every operand width written out explicitly.
// Each rule maps a cell to the same cell with equal operand widths, extending or
// truncating an operand as Yosys (and Amaranth) define it; _TECHMAP_FAIL_ stops the
// recursion once the widths agree. Zero-width operands read as zero.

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
  generate
    if (A_WIDTH == 0) assign AA = 0;
    else if (A_WIDTH >= Y_WIDTH) assign AA = A[Y_WIDTH-1:0];
    else if (S) assign AA = {{(Y_WIDTH-A_WIDTH){A[A_WIDTH-1]}}, A};
    else assign AA = {{(Y_WIDTH-A_WIDTH){1'b0}}, A};
    if (B_WIDTH == 0) assign BB = 0;
    else if (B_WIDTH >= Y_WIDTH) assign BB = B[Y_WIDTH-1:0];
    else if (S) assign BB = {{(Y_WIDTH-B_WIDTH){B[B_WIDTH-1]}}, B};
    else assign BB = {{(Y_WIDTH-B_WIDTH){1'b0}}, B};
    if (_TECHMAP_CELLTYPE_ == "$add")
      \$add #(.A_SIGNED(0), .B_SIGNED(0), .A_WIDTH(Y_WIDTH), .B_WIDTH(Y_WIDTH), .Y_WIDTH(Y_WIDTH))
        _TECHMAP_REPLACE_ (.A(AA), .B(BB), .Y(Y));
    else
      \$sub #(.A_SIGNED(0), .B_SIGNED(0), .A_WIDTH(Y_WIDTH), .B_WIDTH(Y_WIDTH), .Y_WIDTH(Y_WIDTH))
        _TECHMAP_REPLACE_ (.A(AA), .B(BB), .Y(Y));
  endgenerate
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
  generate
    if (A_WIDTH == 0) assign AA = 0;
    else if (A_WIDTH == W) assign AA = A;
    else if (S) assign AA = {{(W-A_WIDTH){A[A_WIDTH-1]}}, A};
    else assign AA = {{(W-A_WIDTH){1'b0}}, A};
    if (B_WIDTH == 0) assign BB = 0;
    else if (B_WIDTH == W) assign BB = B;
    else if (S) assign BB = {{(W-B_WIDTH){B[B_WIDTH-1]}}, B};
    else assign BB = {{(W-B_WIDTH){1'b0}}, B};
    if (Y_WIDTH == 1) assign Y = R;
    else assign Y = {{(Y_WIDTH-1){1'b0}}, R};
    if (_TECHMAP_CELLTYPE_ == "$eq")
      \$eq #(.A_SIGNED(S), .B_SIGNED(S), .A_WIDTH(W), .B_WIDTH(W), .Y_WIDTH(1))
        _TECHMAP_REPLACE_ (.A(AA), .B(BB), .Y(R));
    else if (_TECHMAP_CELLTYPE_ == "$ne")
      \$ne #(.A_SIGNED(S), .B_SIGNED(S), .A_WIDTH(W), .B_WIDTH(W), .Y_WIDTH(1))
        _TECHMAP_REPLACE_ (.A(AA), .B(BB), .Y(R));
    else if (_TECHMAP_CELLTYPE_ == "$lt")
      \$lt #(.A_SIGNED(S), .B_SIGNED(S), .A_WIDTH(W), .B_WIDTH(W), .Y_WIDTH(1))
        _TECHMAP_REPLACE_ (.A(AA), .B(BB), .Y(R));
    else if (_TECHMAP_CELLTYPE_ == "$le")
      \$le #(.A_SIGNED(S), .B_SIGNED(S), .A_WIDTH(W), .B_WIDTH(W), .Y_WIDTH(1))
        _TECHMAP_REPLACE_ (.A(AA), .B(BB), .Y(R));
    else if (_TECHMAP_CELLTYPE_ == "$gt")
      \$gt #(.A_SIGNED(S), .B_SIGNED(S), .A_WIDTH(W), .B_WIDTH(W), .Y_WIDTH(1))
        _TECHMAP_REPLACE_ (.A(AA), .B(BB), .Y(R));
    else
      \$ge #(.A_SIGNED(S), .B_SIGNED(S), .A_WIDTH(W), .B_WIDTH(W), .Y_WIDTH(1))
        _TECHMAP_REPLACE_ (.A(AA), .B(BB), .Y(R));
  endgenerate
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
  generate
    if (Y_WIDTH == 1) assign Y = R;
    else assign Y = {{(Y_WIDTH-1){1'b0}}, R};
  endgenerate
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
  localparam W = A_WIDTH > Y_WIDTH ? A_WIDTH : Y_WIDTH;
  wire [W-1:0] AA;
  wire [W-1:0] T;
  generate
    if (A_WIDTH == 0) assign AA = 0;
    else if (A_WIDTH == 0) assign AA = 0;
    else if (A_WIDTH == W) assign AA = A;
    else if (A_SIGNED) assign AA = {{(W-A_WIDTH){A[A_WIDTH-1]}}, A};
    else assign AA = {{(W-A_WIDTH){1'b0}}, A};
    assign Y = T[Y_WIDTH-1:0];
    if (_TECHMAP_CELLTYPE_ == "$shl")
      \$shl #(.A_SIGNED(A_SIGNED), .B_SIGNED(B_SIGNED), .A_WIDTH(W), .B_WIDTH(B_WIDTH), .Y_WIDTH(W))
        _TECHMAP_REPLACE_ (.A(AA), .B(B), .Y(T));
    else if (_TECHMAP_CELLTYPE_ == "$shr")
      \$shr #(.A_SIGNED(A_SIGNED), .B_SIGNED(B_SIGNED), .A_WIDTH(W), .B_WIDTH(B_WIDTH), .Y_WIDTH(W))
        _TECHMAP_REPLACE_ (.A(AA), .B(B), .Y(T));
    else if (_TECHMAP_CELLTYPE_ == "$sshl")
      \$sshl #(.A_SIGNED(A_SIGNED), .B_SIGNED(B_SIGNED), .A_WIDTH(W), .B_WIDTH(B_WIDTH), .Y_WIDTH(W))
        _TECHMAP_REPLACE_ (.A(AA), .B(B), .Y(T));
    else if (_TECHMAP_CELLTYPE_ == "$sshr")
      \$sshr #(.A_SIGNED(A_SIGNED), .B_SIGNED(B_SIGNED), .A_WIDTH(W), .B_WIDTH(B_WIDTH), .Y_WIDTH(W))
        _TECHMAP_REPLACE_ (.A(AA), .B(B), .Y(T));
    else
      \$shift #(.A_SIGNED(A_SIGNED), .B_SIGNED(B_SIGNED), .A_WIDTH(W), .B_WIDTH(B_WIDTH), .Y_WIDTH(W))
        _TECHMAP_REPLACE_ (.A(AA), .B(B), .Y(T));
  endgenerate
endmodule
