# ops/conv3d_gemm: the strided 3x3x3 convolution as an implicit GEMM: the gather of the taps'
# input vec4s, and the Winograd GEMM kernel with one point and the bias, residual and activation
# fused into its store (DIRECT_OUT; NT tiles x MO output vec4s, fp32 or fp16 weight storage);
# the k2 s2 transposed convolution as the same kernel on the input volume itself with a weight
# block per output block and parity, scattering to the output parities (SCATTER_OUT).
ep_shader(NAME conv3d_gather SOURCE conv3d_gather.comp)
foreach(tile "2;4" "1;8" "2;2" "2;8")
  list(GET tile 0 nt)
  list(GET tile 1 mo)
  ep_shader(NAME conv3d_gemm_nt${nt}_mo${mo} SOURCE winograd3d_gemm.comp DEFINES NT=${nt} MO=${mo} DIRECT_OUT=1)
  ep_shader(NAME conv3d_gemm_nt${nt}_mo${mo}_f16w SOURCE winograd3d_gemm.comp DEFINES NT=${nt} MO=${mo} FP16_W=1 DIRECT_OUT=1)
  ep_shader(NAME conv_transpose3d_gemm_nt${nt}_mo${mo} SOURCE winograd3d_gemm.comp
            DEFINES NT=${nt} MO=${mo} DIRECT_OUT=1 SCATTER_OUT=1)
  ep_shader(NAME conv_transpose3d_gemm_nt${nt}_mo${mo}_f16w SOURCE winograd3d_gemm.comp
            DEFINES NT=${nt} MO=${mo} FP16_W=1 DIRECT_OUT=1 SCATTER_OUT=1)
endforeach()
