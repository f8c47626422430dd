# ops/generative_conv: tile variants (RX parents x OCV output vec4s per invocation), each with
# shared (subgroup-shuffled) weight loads and a plain fallback, through storage buffers or
# (_texel) texel buffers; the choice is in ops/generative_conv.cpp.
ep_tiled_shaders(PREFIX generative_conv SOURCE generative_conv.comp TILES 4x8 4x4 4x1 2x2)
