# ops/prefix_scan: MODE is a specialization constant.
ep_shader(NAME prefix_scan SOURCE prefix_scan.comp)
