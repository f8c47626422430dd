# ops/voxel_hash: MODE is a specialization constant; the exact voxel division needs float64,
# the fallback does without.
ep_shader(NAME voxel_hash SOURCE voxel_hash.comp DEFINES EXACT_F64=1)
ep_shader(NAME voxel_hash_f32 SOURCE voxel_hash.comp DEFINES EXACT_F64=0)
