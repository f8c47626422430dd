# ops/sparse_conv: tile variants (RX rows x OCV output vec4s per invocation), each with shared
# (subgroup-shuffled) weight loads and a plain fallback, through storage buffers or (_texel)
# texel buffers; K, activation, residual and subgroup size are specialization constants.
# Tiles: the automatic choices (ops/sparse_conv.cpp) and those bench/bench_sparse_conv compares.
ep_tiled_shaders(PREFIX sparse_conv SOURCE sparse_conv.comp TILES 2x2 4x1 1x4 2x4 2x8 1x8 4x4 4x8)
