# ops/sparse_union: MODE is a specialization constant.
ep_shader(NAME sparse_union SOURCE sparse_union.comp)
