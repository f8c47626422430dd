# ops/softmax: MASK is a specialization constant; softmax_subgroup reduces each row in a subgroup.
ep_shader(NAME softmax SOURCE softmax.comp)
ep_shader(NAME softmax_subgroup SOURCE softmax.comp DEFINES SUBGROUP)
