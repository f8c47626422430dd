# ops/ground_boxes: MODE is a specialization constant.
ep_shader(NAME ground_boxes SOURCE ground_boxes.comp)
