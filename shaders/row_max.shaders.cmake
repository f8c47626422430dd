# ops/row_max: COL_MASK and ROW_MASK are specialization constants.
ep_shader(NAME row_max SOURCE row_max.comp)
