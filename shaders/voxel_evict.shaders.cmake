# ops/voxel_evict: MODE is a specialization constant.
ep_shader(NAME voxel_evict SOURCE voxel_evict.comp)
