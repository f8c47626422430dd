#version 450
// BGR8 -> normalised RGB C4 floats. Invocation k unpacks pixels 4k..4k+3 from words 3k..3k+2
// (twelve bytes: B, G, R per pixel); the last one reads only the words that exist.

layout(local_size_x = 64) in;

layout(std430, binding = 0) readonly buffer In { uint words[]; };
layout(std430, binding = 1) writeonly buffer O { vec4 o[]; };
layout(push_constant) uniform Push {
  uint pixels;
  uint word_count;
  float mean_r, mean_g, mean_b;  // scalars: a vec3 member would be 16-byte aligned
  float std_r, std_g, std_b;
} p;

uint byte_at(uint w[3], uint j) { return (w[j >> 2] >> ((j & 3u) * 8u)) & 0xffu; }

void main() {
  uint k = gl_GlobalInvocationID.x + gl_GlobalInvocationID.y * gl_NumWorkGroups.x * gl_WorkGroupSize.x;
  uint first = k * 4u;
  if (first >= p.pixels) return;
  uint w[3];
  for (uint j = 0u; j < 3u; ++j) {
    uint idx = k * 3u + j;
    w[j] = idx < p.word_count ? words[idx] : 0u;
  }
  for (uint q = 0u; q < 4u; ++q) {
    if (first + q >= p.pixels) break;
    vec3 bgr = vec3(float(byte_at(w, q * 3u)), float(byte_at(w, q * 3u + 1u)), float(byte_at(w, q * 3u + 2u)));
    vec3 mean = vec3(p.mean_r, p.mean_g, p.mean_b);
    vec3 std_dev = vec3(p.std_r, p.std_g, p.std_b);
    o[first + q] = vec4((bgr.zyx - mean) / std_dev, 0.0);
  }
}
