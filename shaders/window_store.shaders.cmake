# ops/view_fusion: the window store.
ep_shader(NAME window_store SOURCE window_store.comp)
