# Probes of the gather-GEMM sparse convolution (bench/bench_sparse_conv, EP_BENCH_SPARSE_PROBES=1)
# at the tile the full-width shapes take: without its texel reads (probe1), and without its
# weight shuffles too (probe2). No runtime path dispatches them.
foreach(probe 1 2)
  ep_shader(NAME sparse_gemm_r4_oc8_texel_probe${probe} SOURCE sparse_gemm.comp DEFINES PASS=3 RX=4 OCV=8 TEXEL=1 PROBE=${probe})
endforeach()
