#include "embodied/nets/weight_store.h"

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
