# ops/matmul: tile, weight layout, activation, bias and residual are specialization constants;
# matmul_f16w reads W as packed halves; the _l64 variants load through 64-bit words.
ep_shader(NAME matmul SOURCE matmul.comp)
ep_shader(NAME matmul_f16w SOURCE matmul.comp DEFINES FP16_W)
ep_shader(NAME matmul_l64 SOURCE matmul.comp DEFINES LOAD64)
ep_shader(NAME matmul_f16w_l64 SOURCE matmul.comp DEFINES FP16_W LOAD64)
# matmul_sg: the subgroup-shared variant (ROWS x COLS4 register tiles; texel or storage reads);
# the tiles are the ones ops/matmul.cpp lists.
foreach(tile 4x4 2x8 4x8 8x4 4x2 2x4 4x1 8x2)
  string(REPLACE "x" ";" rc ${tile})
  list(GET rc 0 r)
  list(GET rc 1 c)
  ep_shader(NAME matmul_sg_r${r}_c${c}_texel SOURCE matmul_sg.comp DEFINES ROWS=${r} COLS4=${c} TEXEL=1)
  ep_shader(NAME matmul_sg_r${r}_c${c} SOURCE matmul_sg.comp DEFINES ROWS=${r} COLS4=${c} TEXEL=0)
endforeach()
# matmul_tiled: shared-memory 64 x 64 blocks for GPUs, fp32 or fp16 arithmetic, fp32 or fp16 weights.
ep_shader(NAME matmul_tiled SOURCE matmul_tiled.comp)
ep_shader(NAME matmul_tiled_f16w SOURCE matmul_tiled.comp DEFINES FP16_W)
ep_shader(NAME matmul_tiled_fp16 SOURCE matmul_tiled.comp DEFINES FP16)
ep_shader(NAME matmul_tiled_fp16_f16w SOURCE matmul_tiled.comp DEFINES FP16 FP16_W)
