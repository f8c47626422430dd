# ops/sparse_norm: MODE and ACT are specialization constants.
ep_shader(NAME sparse_instance_norm SOURCE sparse_instance_norm.comp)
