// WeightStore: host copies of packed weights, kept alive from recording until the graph is
// built (GraphBuilder uploads initial data in build()); release() frees them afterwards.
// A plan-only store (dry-run planning, vk::GraphBuilder::plan()) declares every tensor with its
// size and keeps no data; loaders of large layers ask plan_only() and skip reading weights.
#pragma once

#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "embodied/nets/tensor_source.h"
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
  // A weights tensor packed when the graph uploads it (vk::GraphBuilder::PieceProducer), piece
  // by piece: `fill(first, out)` writes floats [first, first + out.size()) of `floats` (or IEEE
  // halves of `halves`, padded to a whole word), pieces being whole multiples of `unit` values
  // (0 = the whole tensor at once). It may read the tensor source, which must outlive the build.
  // Large layers use these so that only one piece of their packed weights is ever on the host
  // (the host peak at start-up). A plan-only store reserves the bytes and never calls `fill`.
  using FloatFill = std::function<Status(uint64_t first, std::span<float> out)>;
  using HalfFill = std::function<Status(uint64_t first, std::span<uint16_t> out)>;
  vk::TensorId add_deferred(vk::GraphBuilder& g, std::string name, uint64_t floats, uint64_t unit, FloatFill fill);
  vk::TensorId add_halves_deferred(vk::GraphBuilder& g, std::string name, uint64_t halves, uint64_t unit, HalfFill fill);
  // A layer's packed weights and bias as two tensors made by one `pack` call: deferred (run when
  // the first of the two is uploaded; its output freed after the second) when `src` is
  // persistent, at once otherwise. `pack` may read `src` and nothing else that could go away.
  using PairPack = std::function<Status(std::vector<float>& weights, std::vector<float>& bias)>;
  struct TensorPair {
    vk::TensorId weights = vk::kNoTensor, bias = vk::kNoTensor;
  };
  Expected<TensorPair> add_packed_pair(vk::GraphBuilder& g, const TensorSource& src, const std::string& weights_name,
                                       uint64_t weight_floats, const std::string& bias_name, uint64_t bias_floats,
                                       PairPack pack);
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
