# ops/row_carry: MODE is a specialization constant.
ep_shader(NAME row_carry SOURCE row_carry.comp)
