# ops/embedding: FP16_WORDS is a specialization constant.
ep_shader(NAME embedding SOURCE embedding.comp)
