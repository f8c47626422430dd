# ops/layer_norm: sizes and eps are push constants.
ep_shader(NAME layer_norm SOURCE layer_norm.comp)
