# ops/sparse_pool: K (kernel map entries per row) is a specialization constant.
ep_shader(NAME sparse_max_pool SOURCE sparse_max_pool.comp)
