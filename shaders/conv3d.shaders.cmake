# ops/conv3d: dense 3D convolution tile variants (PZ output z values x OCV output vec4s per
# invocation) with shared (subgroup-shuffled) weight loads, fp32 or fp16 weight storage, the
# input and weights through storage or (_texel) texel buffers; one plain fallback per storage type for
# devices without subgroup shuffles. Kernel size, stride,
# activation, residual mode and subgroup size are specialization constants. The transposed
# k2 s2 convolution has its own shader.
ep_shader(NAME conv3d_pz4_oc2 SOURCE conv3d.comp DEFINES PZ=4 OCV=2)
ep_shader(NAME conv3d_pz4_oc2_texel SOURCE conv3d.comp DEFINES PZ=4 OCV=2 TEXEL=1)
ep_shader(NAME conv3d_pz2_oc4 SOURCE conv3d.comp DEFINES PZ=2 OCV=4)
ep_shader(NAME conv3d_pz2_oc4_texel SOURCE conv3d.comp DEFINES PZ=2 OCV=4 TEXEL=1)
ep_shader(NAME conv3d_pz4_oc4 SOURCE conv3d.comp DEFINES PZ=4 OCV=4)
ep_shader(NAME conv3d_pz4_oc4_texel SOURCE conv3d.comp DEFINES PZ=4 OCV=4 TEXEL=1)
ep_shader(NAME conv3d_pz1_oc4 SOURCE conv3d.comp DEFINES PZ=1 OCV=4)
ep_shader(NAME conv3d_pz1_oc4_texel SOURCE conv3d.comp DEFINES PZ=1 OCV=4 TEXEL=1)
ep_shader(NAME conv3d_pz4_oc2_f16w SOURCE conv3d.comp DEFINES PZ=4 OCV=2 FP16_W=1)
ep_shader(NAME conv3d_pz4_oc2_f16w_texel SOURCE conv3d.comp DEFINES PZ=4 OCV=2 FP16_W=1 TEXEL=1)
ep_shader(NAME conv3d_pz2_oc4_f16w SOURCE conv3d.comp DEFINES PZ=2 OCV=4 FP16_W=1)
ep_shader(NAME conv3d_pz2_oc4_f16w_texel SOURCE conv3d.comp DEFINES PZ=2 OCV=4 FP16_W=1 TEXEL=1)
ep_shader(NAME conv3d_pz4_oc4_f16w SOURCE conv3d.comp DEFINES PZ=4 OCV=4 FP16_W=1)
ep_shader(NAME conv3d_pz4_oc4_f16w_texel SOURCE conv3d.comp DEFINES PZ=4 OCV=4 FP16_W=1 TEXEL=1)
ep_shader(NAME conv3d_pz1_oc4_f16w SOURCE conv3d.comp DEFINES PZ=1 OCV=4 FP16_W=1)
ep_shader(NAME conv3d_pz1_oc4_f16w_texel SOURCE conv3d.comp DEFINES PZ=1 OCV=4 FP16_W=1 TEXEL=1)
ep_shader(NAME conv3d_pz4_oc2_plain SOURCE conv3d.comp DEFINES PZ=4 OCV=2 SHARED_WEIGHTS=0)
ep_shader(NAME conv3d_pz4_oc2_texel_plain SOURCE conv3d.comp DEFINES PZ=4 OCV=2 SHARED_WEIGHTS=0 TEXEL=1)
ep_shader(NAME conv3d_pz4_oc2_f16w_plain SOURCE conv3d.comp DEFINES PZ=4 OCV=2 FP16_W=1 SHARED_WEIGHTS=0)
ep_shader(NAME conv3d_pz4_oc2_f16w_texel_plain SOURCE conv3d.comp DEFINES PZ=4 OCV=2 FP16_W=1 SHARED_WEIGHTS=0 TEXEL=1)
ep_shader(NAME conv_transpose3d_pz4_oc2 SOURCE conv_transpose3d.comp DEFINES PZ=4 OCV=2)
ep_shader(NAME conv_transpose3d_pz4_oc2_texel SOURCE conv_transpose3d.comp DEFINES PZ=4 OCV=2 TEXEL=1)
ep_shader(NAME conv_transpose3d_pz4_oc2_f16w SOURCE conv_transpose3d.comp DEFINES PZ=4 OCV=2 FP16_W=1)
ep_shader(NAME conv_transpose3d_pz4_oc2_f16w_texel SOURCE conv_transpose3d.comp DEFINES PZ=4 OCV=2 FP16_W=1 TEXEL=1)
ep_shader(NAME conv_transpose3d_pz4_oc2_plain SOURCE conv_transpose3d.comp DEFINES PZ=4 OCV=2 SHARED_WEIGHTS=0)
ep_shader(NAME conv_transpose3d_pz4_oc2_texel_plain SOURCE conv_transpose3d.comp DEFINES PZ=4 OCV=2 SHARED_WEIGHTS=0 TEXEL=1)
ep_shader(NAME conv_transpose3d_pz4_oc2_f16w_plain SOURCE conv_transpose3d.comp DEFINES PZ=4 OCV=2 FP16_W=1 SHARED_WEIGHTS=0)
ep_shader(NAME conv_transpose3d_pz4_oc2_f16w_texel_plain SOURCE conv_transpose3d.comp DEFINES PZ=4 OCV=2 FP16_W=1 SHARED_WEIGHTS=0 TEXEL=1)
