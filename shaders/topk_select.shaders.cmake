# ops/topk_select: MODE is a specialization constant.
ep_shader(NAME topk_select SOURCE topk_select.comp)
