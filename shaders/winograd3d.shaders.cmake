# ops/winograd3d: Winograd F(2x2x2, 3x3x3) for the stride-1 3x3x3 convolutions: the input
# transform, the 64-point GEMM (NT tiles x MO output vec4s per invocation, fp32 or fp16 weight
# storage, texel reads, subgroup-shuffled weights) and the output transform with bias, residual
# and activation (specialization constants).
ep_shader(NAME winograd3d_input SOURCE winograd3d_input.comp)
ep_shader(NAME winograd3d_output SOURCE winograd3d_output.comp)
foreach(tile "2;4" "1;8" "2;2" "1;4" "4;2")
  list(GET tile 0 nt)
  list(GET tile 1 mo)
  ep_shader(NAME winograd3d_gemm_nt${nt}_mo${mo} SOURCE winograd3d_gemm.comp DEFINES NT=${nt} MO=${mo})
  ep_shader(NAME winograd3d_gemm_nt${nt}_mo${mo}_f16w SOURCE winograd3d_gemm.comp DEFINES NT=${nt} MO=${mo} FP16_W=1)
endforeach()
