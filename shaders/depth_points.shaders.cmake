# ops/depth_points: MODE is a specialization constant. The exact unprojection needs float64;
# the _f32 variants do without. The _i32 variants sample with 32-bit words only (no shaderInt64).
ep_shader(NAME depth_points SOURCE depth_points.comp DEFINES EXACT_F64=1 INDEX_I64=1)
ep_shader(NAME depth_points_i32 SOURCE depth_points.comp DEFINES EXACT_F64=1 INDEX_I64=0)
ep_shader(NAME depth_points_f32 SOURCE depth_points.comp DEFINES EXACT_F64=0 INDEX_I64=1)
ep_shader(NAME depth_points_f32_i32 SOURCE depth_points.comp DEFINES EXACT_F64=0 INDEX_I64=0)
