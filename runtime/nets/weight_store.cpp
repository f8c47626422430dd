#include "embodied/nets/weight_store.h"

#include <algorithm>
#include <cstring>

#include "embodied/ops/half.h"

namespace ep::nets {

vk::TensorId WeightStore::add(vk::GraphBuilder& g, std::string name, std::vector<float> data) {
  const uint64_t n = data.size() * sizeof(float);
  bytes_ += n;
  if (plan_only_) return g.tensor(name, n, vk::MemoryCategory::kWeights);
  blobs_.push_back(std::move(data));
  return g.tensor(name, n, vk::MemoryCategory::kWeights, blobs_.back().data());
}

vk::TensorId WeightStore::add_halves(vk::GraphBuilder& g, std::string name, std::vector<uint16_t> data) {
  const uint64_t n = data.size() * sizeof(uint16_t);
  bytes_ += n;
  if (plan_only_) return g.tensor(name, n, vk::MemoryCategory::kWeights);
  halves_.push_back(std::move(data));
  return g.tensor(name, n, vk::MemoryCategory::kWeights, halves_.back().data());
}

vk::TensorId WeightStore::add_deferred(vk::GraphBuilder& g, std::string name, uint64_t floats, uint64_t unit,
                                       FloatFill fill) {
  const uint64_t n = floats * sizeof(float);
  bytes_ += n;
  if (plan_only_) return g.tensor(name, n, vk::MemoryCategory::kWeights);
  return g.tensor(name, n, vk::MemoryCategory::kWeights, unit * sizeof(float),
                  [fill = std::move(fill)](uint64_t offset, std::span<uint8_t> b) {
                    return fill(offset / sizeof(float), std::span<float>(reinterpret_cast<float*>(b.data()), b.size() / sizeof(float)));
                  });
}

vk::TensorId WeightStore::add_halves_deferred(vk::GraphBuilder& g, std::string name, uint64_t halves, uint64_t unit,
                                              HalfFill fill) {
  const uint64_t padded = halves + (halves & 1);
  const uint64_t n = padded * sizeof(uint16_t);
  bytes_ += n;
  if (plan_only_) return g.tensor(name, n, vk::MemoryCategory::kWeights);
  // Pieces of whole 32-bit words (uploads copy words): an odd unit is doubled.
  const uint64_t unit_bytes = unit * sizeof(uint16_t) * (1 + (unit & 1));
  return g.tensor(name, n, vk::MemoryCategory::kWeights, unit_bytes,
                  [fill = std::move(fill), halves](uint64_t offset, std::span<uint8_t> b) {
                    const uint64_t first = offset / sizeof(uint16_t);
                    auto* out = reinterpret_cast<uint16_t*>(b.data());
                    const uint64_t count = std::min<uint64_t>(b.size() / sizeof(uint16_t), halves - first);
                    std::fill(out + count, out + b.size() / sizeof(uint16_t), uint16_t(0));  // the padding half
                    return fill(first, std::span<uint16_t>(out, count));
                  });
}

Expected<WeightStore::TensorPair> WeightStore::add_packed_pair(vk::GraphBuilder& g, const TensorSource& src,
                                                              const std::string& weights_name, uint64_t weight_floats,
                                                              const std::string& bias_name, uint64_t bias_floats,
                                                              PairPack pack) {
  struct Packed {
    PairPack pack;
    std::vector<float> w, b;
    bool ready = false;
    Status make(uint64_t wn, uint64_t bn) {
      if (ready) return Status::ok();
      w.assign(wn, 0.f);
      b.assign(bn, 0.f);
      EP_RETURN_IF_ERROR(pack(w, b));
      if (w.size() != wn || b.size() != bn)
        return Status::error(StatusCode::kInternal, "packed %zu + %zu floats, planned %llu + %llu", w.size(), b.size(),
                             static_cast<unsigned long long>(wn), static_cast<unsigned long long>(bn));
      ready = true;
      pack = nullptr;  // what it captured is not needed again
      return Status::ok();
    }
  };
  auto p = std::make_shared<Packed>();
  p->pack = std::move(pack);
  if (plan_only_) {
    TensorPair pair;
    pair.weights = reserve(g, weights_name, weight_floats * sizeof(float));
    pair.bias = reserve(g, bias_name, bias_floats * sizeof(float));
    return pair;
  }
  if (!src.persistent()) EP_RETURN_IF_ERROR(p->make(weight_floats, bias_floats));
  TensorPair pair;
  // Uploaded in declaration order: the weights first, then the bias, which frees the copy.
  pair.weights = add_deferred(g, weights_name, weight_floats, 0, [p, weight_floats, bias_floats](uint64_t, std::span<float> out) {
    EP_RETURN_IF_ERROR(p->make(weight_floats, bias_floats));
    std::copy(p->w.begin(), p->w.end(), out.begin());
    p->w = {};
    return Status::ok();
  });
  pair.bias = add_deferred(g, bias_name, bias_floats, 0, [p, weight_floats, bias_floats](uint64_t, std::span<float> out) {
    EP_RETURN_IF_ERROR(p->make(weight_floats, bias_floats));
    std::copy(p->b.begin(), p->b.end(), out.begin());
    p->b = {};
    return Status::ok();
  });
  return pair;
}

vk::TensorId WeightStore::reserve(vk::GraphBuilder& g, std::string name, uint64_t bytes) {
  bytes_ += bytes;
  return g.tensor(name, bytes, vk::MemoryCategory::kWeights);
}

vk::TensorId WeightStore::add_halves(vk::GraphBuilder& g, std::string name, const std::vector<float>& data) {
  std::vector<uint16_t> h(data.size() + (data.size() & 1), 0);
  ops::floats_to_halves(data.data(), data.size(), h.data());
  return add_halves(g, std::move(name), std::move(h));
}

}  // namespace ep::nets
