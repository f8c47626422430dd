# ops/conv2d's Winograd transforms: F(2x2, 3x3) and F(4x4, 3x3), input and output passes, each
# reading through a texel buffer (_texel) or a storage buffer; activation and residual are
# specialization constants of the output pass.
foreach(m 2 4)
  foreach(pass input output)
    string(TOUPPER ${pass} PASS)
    ep_shader(NAME winograd${m}_${pass} SOURCE winograd.comp DEFINES M=${m} ${PASS}_TRANSFORM)
    ep_shader(NAME winograd${m}_${pass}_texel SOURCE winograd.comp DEFINES M=${m} ${PASS}_TRANSFORM TEXEL=1)
  endforeach()
endforeach()
