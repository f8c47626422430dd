#version 450
// Implicit-GEMM operand of a 2D convolution (ops/conv2d, Conv2dAlgorithm::kGatherGemm): for every
// output pixel and every input vec4 x tap, the input vec4 that tap reads (zeros in the padding),
// so that the 1x1 variant of conv2d.comp runs the convolution as one GEMM of depth
// K = C4in x KH x KW, with its bias, residual and activation.
//
//   input  [N][C4in][H][W] vec4           V [N][K][Ho][Wo] vec4, k = (c4 * KH + ky) * KW + kx
// (k in the order of the direct kernel's packed weights, so both algorithms pack alike).
// Invocation = (output pixel, input vec4, image): its KH x KW taps; x over the pixels.
#ifndef TEXEL
#define TEXEL 0
#endif
layout(local_size_x = 64) in;
layout(constant_id = 0) const uint KH = 3;
layout(constant_id = 1) const uint KW = 3;
layout(constant_id = 2) const uint STRIDE = 2;

#if TEXEL
layout(binding = 0) uniform samplerBuffer x_texels;
#define LOAD_X(i) texelFetch(x_texels, int(i))
#else
layout(std430, binding = 0) readonly buffer Input { vec4 x[]; };
#define LOAD_X(i) x[i]
#endif
layout(std430, binding = 1) writeonly buffer Gathered { vec4 v[]; };

layout(push_constant) uniform Push {
  uint c4in, h, w;
  uint ho, wo;
  uint pad_y, pad_x;
} p;

void main() {
  const uint t = gl_GlobalInvocationID.x, c = gl_WorkGroupID.y, n = gl_WorkGroupID.z;
  const uint pixels = p.ho * p.wo;
  if (t >= pixels) return;
  const uint oy = t / p.wo, ox = t % p.wo;
  const int iy0 = int(oy * STRIDE) - int(p.pad_y), ix0 = int(ox * STRIDE) - int(p.pad_x);
  const uint in_base = (n * p.c4in + c) * p.h * p.w;
  uint o = (n * p.c4in + c) * KH * KW * pixels + t;  // k = c * KH * KW + tap
  for (uint ky = 0; ky < KH; ++ky) {
    const int iy = iy0 + int(ky);
    const bool row_ok = iy >= 0 && iy < int(p.h);
    for (uint kx = 0; kx < KW; ++kx, o += pixels) {
      const int ix = ix0 + int(kx);
      v[o] = row_ok && ix >= 0 && ix < int(p.w) ? LOAD_X(in_base + uint(iy) * p.w + uint(ix)) : vec4(0.0);
    }
  }
}
