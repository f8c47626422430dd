#version 450
// Winograd F(2x2x2, 3x3x3) input transform (ops/winograd3d): every 4x4x4 input tile (stride 2,
// padding 1, zeros outside the volume) of one vec4 of channels becomes its 64 transformed values
// V = B^T d B along each axis, one per Winograd point.
//
//   input  [C4in][X][Y][Z] vec4 (texels)
//   V      [CCHUNKS][64][CC][TPAD] vec4: channel chunks of CC vec4s, so that one dispatch (one
//          chunk) writes one contiguous range within a storage binding; tile t = (tx*TY+ty)*TZ+tz.
// One dispatch per channel chunk, invocation = (channel of the chunk, tile), tiles fastest.
#extension GL_EXT_control_flow_attributes : require

layout(local_size_x = 64) in;

layout(binding = 0) uniform samplerBuffer x_texels;
layout(std430, binding = 1) writeonly buffer Transformed { vec4 v[]; };  // this chunk's range

layout(push_constant) uniform Push {
  uint xi, yi, zi;
  uint tx, ty, tz;
  uint tpad;      // tiles padded to 16 (256-byte rows)
  uint c_first;   // first channel vec4 of this chunk
  uint c_count;   // channel vec4s in this chunk
  uint cc;        // channel vec4s per chunk (the layout's stride)
} p;

// B^T of F(2, 3) on one axis.
void bt(inout vec4 d0, inout vec4 d1, inout vec4 d2, inout vec4 d3) {
  const vec4 a = d0 - d2, b = d1 + d2, c = d2 - d1, d = d1 - d3;
  d0 = a;
  d1 = b;
  d2 = c;
  d3 = d;
}

void main() {
  const uint tiles = p.tx * p.ty * p.tz;
  const uint id = gl_GlobalInvocationID.x;
  if (id >= tiles * p.c_count) return;
  const uint t = id % tiles, cl = id / tiles;
  const uint tz = t % p.tz, ty = (t / p.tz) % p.ty, tx = t / (p.tz * p.ty);
  const int x0 = int(2 * tx) - 1, y0 = int(2 * ty) - 1, z0 = int(2 * tz) - 1;
  const uint base = (p.c_first + cl) * p.xi * p.yi * p.zi;

  vec4 d[4][4][4];
  [[unroll]] for (int a = 0; a < 4; ++a) {
    [[unroll]] for (int b = 0; b < 4; ++b) {
      const int ix = x0 + a, iy = y0 + b;
      const bool col_ok = ix >= 0 && ix < int(p.xi) && iy >= 0 && iy < int(p.yi);
      const uint col = base + (col_ok ? (uint(ix) * p.yi + uint(iy)) * p.zi : 0u);
      [[unroll]] for (int c = 0; c < 4; ++c) {
        const int iz = z0 + c;
        d[a][b][c] = (col_ok && iz >= 0 && iz < int(p.zi)) ? texelFetch(x_texels, int(col + uint(iz))) : vec4(0.0);
      }
      bt(d[a][b][0], d[a][b][1], d[a][b][2], d[a][b][3]);  // along z
    }
  }
  [[unroll]] for (int a = 0; a < 4; ++a)
    [[unroll]] for (int c = 0; c < 4; ++c) bt(d[a][0][c], d[a][1][c], d[a][2][c], d[a][3][c]);  // along y
  [[unroll]] for (int b = 0; b < 4; ++b)
    [[unroll]] for (int c = 0; c < 4; ++c) bt(d[0][b][c], d[1][b][c], d[2][b][c], d[3][b][c]);  // along x

  [[unroll]] for (uint a = 0; a < 4; ++a)
    [[unroll]] for (uint b = 0; b < 4; ++b)
      [[unroll]] for (uint c = 0; c < 4; ++c) v[(((a * 4 + b) * 4 + c) * p.cc + cl) * p.tpad + t] = d[a][b][c];
}
