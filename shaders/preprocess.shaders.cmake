# ops/preprocess: mean and std are push constants.
ep_shader(NAME preprocess SOURCE preprocess.comp)
