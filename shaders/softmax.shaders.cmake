# ops/softmax: MASK is a specialization constant.
ep_shader(NAME softmax SOURCE softmax.comp)
