# ops/matmul: tile, weight layout, activation, bias and residual are specialization constants;
# matmul_f16w reads W as packed halves; the _l64 variants load through 64-bit words.
ep_shader(NAME matmul SOURCE matmul.comp)
ep_shader(NAME matmul_f16w SOURCE matmul.comp DEFINES FP16_W)
ep_shader(NAME matmul_l64 SOURCE matmul.comp DEFINES LOAD64)
ep_shader(NAME matmul_f16w_l64 SOURCE matmul.comp DEFINES FP16_W LOAD64)
