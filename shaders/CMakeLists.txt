# Every shader variant of the project. Each op family lists its own variants here, next to its
# .comp file; the registry is generated from this list (no central switch to edit).

# ops/elementwise
ep_shader(NAME elementwise SOURCE elementwise.comp)

ep_shader_library(ep_shaders)
