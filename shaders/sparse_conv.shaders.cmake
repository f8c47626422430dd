# ops/sparse_conv: tile variants (RX rows x OCV output vec4s per invocation), with shared
# (subgroup-shuffled) weight loads and a plain fallback; K, activation, residual and subgroup
# size are specialization constants.
ep_shader(NAME sparse_conv_r2_oc2 SOURCE sparse_conv.comp DEFINES RX=2 OCV=2 SHARED_WEIGHTS=1)
ep_shader(NAME sparse_conv_r2_oc2_plain SOURCE sparse_conv.comp DEFINES RX=2 OCV=2 SHARED_WEIGHTS=0)
ep_shader(NAME sparse_conv_r4_oc1 SOURCE sparse_conv.comp DEFINES RX=4 OCV=1 SHARED_WEIGHTS=1)
ep_shader(NAME sparse_conv_r4_oc1_plain SOURCE sparse_conv.comp DEFINES RX=4 OCV=1 SHARED_WEIGHTS=0)
ep_shader(NAME sparse_conv_r1_oc4 SOURCE sparse_conv.comp DEFINES RX=1 OCV=4 SHARED_WEIGHTS=1)
ep_shader(NAME sparse_conv_r1_oc4_plain SOURCE sparse_conv.comp DEFINES RX=1 OCV=4 SHARED_WEIGHTS=0)
ep_shader(NAME sparse_conv_r2_oc4 SOURCE sparse_conv.comp DEFINES RX=2 OCV=4 SHARED_WEIGHTS=1)
ep_shader(NAME sparse_conv_r2_oc4_plain SOURCE sparse_conv.comp DEFINES RX=2 OCV=4 SHARED_WEIGHTS=0)
