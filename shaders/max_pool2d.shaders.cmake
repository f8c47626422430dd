# ops/max_pool2d: window and sizes are push constants.
ep_shader(NAME max_pool2d SOURCE max_pool2d.comp)
