# ops/kernel_map: K1 (kernel size per axis) is a specialization constant.
ep_shader(NAME kernel_map SOURCE kernel_map.comp)
