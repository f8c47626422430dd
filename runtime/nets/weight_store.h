// WeightStore: host copies of packed weights, kept alive from recording until the graph is
// built (GraphBuilder uploads initial data in build()); release() frees them afterwards.
// A plan-only store (dry-run planning, vk::GraphBuilder::plan()) declares every tensor with its
// size and keeps no data; loaders of large layers ask plan_only() and skip reading weights.
#pragma once

#include <cstdint>
#include <deque>
#include <string>
#include <vector>

#include "embodied/vk/graph.h"

namespace ep::nets {

class WeightStore {
 public:
  WeightStore() = default;
  explicit WeightStore(bool plan_only) : plan_only_(plan_only) {}
  bool plan_only() const { return plan_only_; }

  // Adds a weights tensor initialised from `data` (moved in and kept until release()).
  vk::TensorId add(vk::GraphBuilder& g, std::string name, std::vector<float> data);
  // IEEE halves (fp16 weight storage), two per 32-bit word: half the bytes.
  vk::TensorId add_halves(vk::GraphBuilder& g, std::string name, std::vector<uint16_t> data);
  // Floats rounded to halves (ops/half.h), padded to a whole word.
  vk::TensorId add_halves(vk::GraphBuilder& g, std::string name, const std::vector<float>& data);
  // A weights tensor of `bytes` without data: only for a plan-only store.
  vk::TensorId reserve(vk::GraphBuilder& g, std::string name, uint64_t bytes);
  void release() {
    blobs_.clear();
    halves_.clear();
  }
  uint64_t bytes() const { return bytes_; }

 private:
  bool plan_only_ = false;
  std::deque<std::vector<float>> blobs_;  // deque: stable addresses as it grows
  std::deque<std::vector<uint16_t>> halves_;
  uint64_t bytes_ = 0;
};

}  // namespace ep::nets
