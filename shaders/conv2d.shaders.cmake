# ops/conv2d: tile variants (PX pixels x OCV output vec4s per invocation), each with shared
# (subgroup-shuffled) weight loads and a plain fallback; kernel size, stride, activation,
# residual and subgroup size are specialization constants.
ep_shader(NAME conv2d_px4_oc2 SOURCE conv2d.comp DEFINES PX=4 OCV=2 SHARED_WEIGHTS=1)
ep_shader(NAME conv2d_px4_oc2_plain SOURCE conv2d.comp DEFINES PX=4 OCV=2 SHARED_WEIGHTS=0)
ep_shader(NAME conv2d_px2_oc4 SOURCE conv2d.comp DEFINES PX=2 OCV=4 SHARED_WEIGHTS=1)
ep_shader(NAME conv2d_px2_oc4_plain SOURCE conv2d.comp DEFINES PX=2 OCV=4 SHARED_WEIGHTS=0)
ep_shader(NAME conv2d_px4_oc1 SOURCE conv2d.comp DEFINES PX=4 OCV=1 SHARED_WEIGHTS=1)
ep_shader(NAME conv2d_px4_oc1_plain SOURCE conv2d.comp DEFINES PX=4 OCV=1 SHARED_WEIGHTS=0)
ep_shader(NAME conv2d_px2_oc2 SOURCE conv2d.comp DEFINES PX=2 OCV=2 SHARED_WEIGHTS=1)
ep_shader(NAME conv2d_px2_oc2_plain SOURCE conv2d.comp DEFINES PX=2 OCV=2 SHARED_WEIGHTS=0)
ep_shader(NAME conv2d_px1_oc4 SOURCE conv2d.comp DEFINES PX=1 OCV=4 SHARED_WEIGHTS=1)
ep_shader(NAME conv2d_px1_oc4_plain SOURCE conv2d.comp DEFINES PX=1 OCV=4 SHARED_WEIGHTS=0)
ep_shader(NAME conv2d_px8_oc1 SOURCE conv2d.comp DEFINES PX=8 OCV=1 SHARED_WEIGHTS=1)
ep_shader(NAME conv2d_px8_oc1_plain SOURCE conv2d.comp DEFINES PX=8 OCV=1 SHARED_WEIGHTS=0)
