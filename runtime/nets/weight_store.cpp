#include "nets/weight_store.h"

namespace ep::nets {

vk::TensorId WeightStore::add(vk::GraphBuilder& g, std::string name, std::vector<float> data) {
  blobs_.push_back(std::move(data));
  const std::vector<float>& d = blobs_.back();
  bytes_ += d.size() * sizeof(float);
  return g.tensor(name, d.size() * sizeof(float), vk::MemoryCategory::kWeights, d.data());
}

}  // namespace ep::nets
