// WeightStore: host copies of packed weights, kept alive from recording until the graph is
// built (GraphBuilder uploads initial data in build()); release() frees them afterwards.
#pragma once

#include <deque>
#include <string>
#include <vector>

#include "vk/graph.h"

namespace ep::nets {

class WeightStore {
 public:
  // Adds a weights tensor initialised from `data` (moved in and kept until release()).
  vk::TensorId add(vk::GraphBuilder& g, std::string name, std::vector<float> data);
  // The same values rounded to IEEE halves (ops/half.h), two per 32-bit word: half the bytes.
  vk::TensorId add_halves(vk::GraphBuilder& g, std::string name, const std::vector<float>& data);
  void release() { blobs_.clear(); }
  uint64_t bytes() const { return bytes_; }

 private:
  std::deque<std::vector<float>> blobs_;  // deque: stable addresses as it grows
  uint64_t bytes_ = 0;
};

}  // namespace ep::nets
