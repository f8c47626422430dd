# Probes of the Winograd GEMM (bench/bench_conv3d, EP_BENCH_WINOGRAD_PROBES=1): the chosen tiles
# without their texel reads (probe1), and without their weight shuffles too (probe2), to split
# the kernel's time between reads, shuffles and multiplies. No runtime path dispatches them.
foreach(tile "2;4" "1;8")
  list(GET tile 0 nt)
  list(GET tile 1 mo)
  foreach(probe 1 2)
    ep_shader(NAME winograd3d_gemm_nt${nt}_mo${mo}_probe${probe} SOURCE winograd3d_gemm.comp DEFINES NT=${nt} MO=${mo} PROBE=${probe})
  endforeach()
endforeach()
