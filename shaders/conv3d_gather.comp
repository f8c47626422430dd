#version 450
// Implicit-GEMM operand of the strided convolution (ops/conv3d_gemm, kernel 3 or 1): for every
// output cell and every tap x input vec4, the input vec4 that tap reads (zeros outside the volume).
//
//   input  [C4in][X][Y][Z] vec4 (texels)
//   V      [KCHUNKS][CC][TPAD] vec4, k = tap * C4in + c4 with tap = (kx * K + ky) * K + kz, the
//          output cell (ox * YO + oy) * ZO + oz; one dispatch per chunk of CC k values, so that
//          each writes one contiguous range within a storage binding.
// Invocation = (output cell, k of the chunk): x over the cells, one workgroup row per k.
layout(local_size_x = 64) in;

layout(binding = 0) uniform samplerBuffer x_texels;
layout(std430, binding = 1) writeonly buffer Gathered { vec4 v[]; };  // this chunk's range

layout(push_constant) uniform Push {
  uint xi, yi, zi;
  uint xo, yo, zo;
  uint kernel, stride, pad;
  uint tpad;     // output cells padded to 16 (256-byte rows)
  uint c4in;
  uint k_first;  // first k of this chunk
  uint k_count;  // k values in this chunk
} p;

void main() {
  const uint cells = p.xo * p.yo * p.zo;
  const uint t = gl_GlobalInvocationID.x, kl = gl_WorkGroupID.y, k = p.k_first + kl;
  if (t >= cells || kl >= p.k_count) return;
  const uint tap = k / p.c4in, c = k % p.c4in;
  const uint oz = t % p.zo, oy = (t / p.zo) % p.yo, ox = t / (p.zo * p.yo);
  const uint kk = p.kernel;
  const int ix = int(ox * p.stride + tap / (kk * kk)) - int(p.pad);
  const int iy = int(oy * p.stride + (tap / kk) % kk) - int(p.pad);
  const int iz = int(oz * p.stride + tap % kk) - int(p.pad);
  const bool ok = ix >= 0 && ix < int(p.xi) && iy >= 0 && iy < int(p.yi) && iz >= 0 && iz < int(p.zi);
  const uint i = ((c * p.xi + uint(ix)) * p.yi + uint(iy)) * p.zi + uint(iz);
  v[kl * p.tpad + t] = ok ? texelFetch(x_texels, int(i)) : vec4(0.0);
}
