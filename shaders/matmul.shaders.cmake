# ops/matmul: tile, weight layout, activation, bias and residual are specialization constants;
# matmul_f16w reads W as packed halves.
ep_shader(NAME matmul SOURCE matmul.comp)
ep_shader(NAME matmul_f16w SOURCE matmul.comp DEFINES FP16_W)
