# ops/dense_grid: MODE (densify, argmax) is a specialization constant.
ep_shader(NAME dense_grid SOURCE dense_grid.comp)
