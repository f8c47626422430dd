# ops/indirect_args
ep_shader(NAME indirect_args SOURCE indirect_args.comp)
