# ops/elementwise: OP and ACT are specialization constants.
ep_shader(NAME elementwise SOURCE elementwise.comp)
