# ops/generative_conv
ep_shader(NAME generative_conv SOURCE generative_conv.comp DEFINES RX=2 OCV=2)
