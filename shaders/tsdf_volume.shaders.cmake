# ops/tsdf_volume: one variant per stage (mark, check, integrate, raycast).
ep_shader(NAME tsdf_mark SOURCE tsdf_volume.comp DEFINES STAGE=0)
ep_shader(NAME tsdf_check SOURCE tsdf_volume.comp DEFINES STAGE=1)
ep_shader(NAME tsdf_integrate SOURCE tsdf_volume.comp DEFINES STAGE=2)
ep_shader(NAME tsdf_raycast SOURCE tsdf_volume.comp DEFINES STAGE=3)
