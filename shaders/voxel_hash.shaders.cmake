# ops/voxel_hash: MODE is a specialization constant.
ep_shader(NAME voxel_hash SOURCE voxel_hash.comp)
