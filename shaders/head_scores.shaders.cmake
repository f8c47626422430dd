# ops/head_scores: MODE is a specialization constant.
ep_shader(NAME head_scores SOURCE head_scores.comp)
