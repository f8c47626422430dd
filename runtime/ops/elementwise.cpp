#include "embodied/ops/elementwise.h"

#include "embodied/ops/dispatch_grid.h"

namespace ep::ops {

Status record_elementwise(vk::GraphBuilder& g, const ElementwiseParams& p, vk::View a, vk::View b, vk::View out) {
  if (p.count == 0 || p.count % 4) return Status(StatusCode::kInvalidArgument, "elementwise: count must be a positive multiple of 4");
  if (p.op == ElementwiseOp::kScaleShift && (p.channels == 0 || p.channels % 4 || p.count % p.channels)) {
    return Status(StatusCode::kInvalidArgument, "elementwise: channels must divide count and be a multiple of 4");
  }
  const uint64_t bytes = uint64_t(p.count) * 4;
  const uint64_t b_bytes = p.op == ElementwiseOp::kScaleShift ? uint64_t(p.channels) * 8 : bytes;
  const bool unary = !b.valid();
  if (unary) {
    if (p.op != ElementwiseOp::kCopy) return Status(StatusCode::kInvalidArgument, "elementwise: binary op without b");
    b = a;
  }
  const uint32_t push[2] = {p.count / 4, p.channels / 4};
  const vk::Arg args[] = {vk::in(a, bytes), vk::in(b, unary ? bytes : b_bytes), vk::out(out, bytes)};
  return g.dispatch("elementwise", {static_cast<uint32_t>(p.op), static_cast<uint32_t>(p.act)}, args, push,
                    sizeof(push), grid_1d(p.count / 4, 64));
}

void elementwise_reference(const ElementwiseParams& p, const float* a, const float* b, float* out) {
  for (uint32_t i = 0; i < p.count; ++i) {
    float x = a[i];
    switch (p.op) {
      case ElementwiseOp::kAdd: x += b[i]; break;
      case ElementwiseOp::kMul: x *= b[i]; break;
      case ElementwiseOp::kScaleShift: {
        const uint32_t c = i % p.channels;
        x = x * b[c] + b[p.channels + c];
        break;
      }
      case ElementwiseOp::kCopy: break;
    }
    out[i] = activate(x, p.act);
  }
}

}  // namespace ep::ops
