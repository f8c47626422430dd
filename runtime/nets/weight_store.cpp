#include "nets/weight_store.h"

#include <cstring>

#include "ops/half.h"

namespace ep::nets {

vk::TensorId WeightStore::add(vk::GraphBuilder& g, std::string name, std::vector<float> data) {
  blobs_.push_back(std::move(data));
  const std::vector<float>& d = blobs_.back();
  bytes_ += d.size() * sizeof(float);
  return g.tensor(name, d.size() * sizeof(float), vk::MemoryCategory::kWeights, d.data());
}

vk::TensorId WeightStore::add_halves(vk::GraphBuilder& g, std::string name, const std::vector<float>& data) {
  std::vector<uint16_t> h(data.size() + (data.size() & 1), 0);
  ops::floats_to_halves(data.data(), data.size(), h.data());
  std::vector<float> words(h.size() / 2);
  std::memcpy(words.data(), h.data(), h.size() * 2);
  return add(g, std::move(name), std::move(words));
}

}  // namespace ep::nets
