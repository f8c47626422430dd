# ops/view_fusion: MODE is a specialization constant; the exact projection divisions use
# float64, the fallback float32.
ep_shader(NAME view_fusion SOURCE view_fusion.comp DEFINES EXACT_F64=1)
ep_shader(NAME view_fusion_f32 SOURCE view_fusion.comp DEFINES EXACT_F64=0)
