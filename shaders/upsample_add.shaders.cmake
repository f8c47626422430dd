# ops/upsample_add: sizes and scales are push constants.
ep_shader(NAME upsample_add SOURCE upsample_add.comp)
