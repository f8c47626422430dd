# ops/depth_pyramid: one variant per stage; the bilateral radius is a specialization constant.
ep_shader(NAME depth_convert SOURCE depth_pyramid.comp DEFINES STAGE=0)
ep_shader(NAME depth_downsample SOURCE depth_pyramid.comp DEFINES STAGE=1)
ep_shader(NAME depth_normals SOURCE depth_pyramid.comp DEFINES STAGE=2)
