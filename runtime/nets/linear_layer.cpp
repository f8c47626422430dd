#include "embodied/nets/linear_layer.h"

namespace ep::nets {

Status LinearLayer::record(vk::GraphBuilder& g, uint32_t m, vk::View a, vk::View out, vk::View residual, uint32_t lda,
                           uint32_t ldo, uint32_t ldr) const {
  ops::MatmulParams p = params;
  p.m = m;
  p.lda = lda;
  p.ldo = ldo;
  p.ldr = ldr;
  return ops::record_matmul(g, p, a, weights, bias, residual, out);
}

Expected<LinearLayer> load_linear(vk::GraphBuilder& g, WeightStore& store, const TensorSource& src,
                                  const std::string& weight_key, const std::string& bias_key, const LinearOptions& o) {
  EP_ASSIGN_OR_RETURN(HostTensor w, src.get(weight_key));
  if (!(w.shape.size() == 2 || (w.shape.size() == 3 && w.shape[2] == 1))) {
    return Status::error(StatusCode::kInvalidArgument, "'%s' has shape %s, expected [out, in]", weight_key.c_str(),
                         shape_string(w.shape).c_str());
  }
  const uint32_t out_all = uint32_t(w.shape[0]), in = uint32_t(w.shape[1]);
  const uint32_t rows = o.rows ? o.rows : out_all - o.first_row;
  if (o.first_row + rows > out_all) {
    return Status::error(StatusCode::kInvalidArgument, "'%s': rows %u..%u beyond its %u", weight_key.c_str(), o.first_row,
                         o.first_row + rows, out_all);
  }
  const uint32_t k = o.k_pad ? o.k_pad : in, n = o.n_pad ? o.n_pad : rows;
  if (k < in || n < rows || k % 4 || n % 4) {
    return Status::error(StatusCode::kInvalidArgument, "'%s': widths %u x %u cannot pad to %u x %u (multiples of 4)",
                         weight_key.c_str(), rows, in, n, k);
  }
  std::vector<float> wp(size_t(n) * k, 0.f), bp(n, 0.f);
  for (uint32_t r = 0; r < rows; ++r)
    for (uint32_t c = 0; c < in; ++c) wp[size_t(r) * k + c] = w.data[size_t(o.first_row + r) * in + c];
  LinearLayer l;
  l.params.k = k;
  l.params.n = n;
  l.params.w_layout = ops::WeightLayout::kNK;
  l.params.act = o.act;
  l.params.residual = o.residual;
  l.params.fp16_weights = o.fp16;
  l.weights = o.fp16 ? store.add_halves(g, weight_key, wp) : store.add(g, weight_key, std::move(wp));
  if (!bias_key.empty()) {
    EP_ASSIGN_OR_RETURN(HostTensor b, src.get(bias_key));
    if (b.data.size() != out_all) {
      return Status::error(StatusCode::kInvalidArgument, "'%s' has %zu values, expected %u", bias_key.c_str(), b.data.size(),
                           out_all);
    }
    for (uint32_t r = 0; r < rows; ++r) bp[r] = b.data[o.first_row + r];
    l.params.bias = true;
    l.bias = store.add(g, bias_key, std::move(bp));
  }
  return l;
}

}  // namespace ep::nets
