# ops/compact_rows: MODE is a specialization constant.
ep_shader(NAME compact_rows SOURCE compact_rows.comp)
