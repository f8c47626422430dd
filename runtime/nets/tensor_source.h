// Where networks get their weights at start-up: fp32 host tensors by official key name
// (models/FORMAT.md), already batch-norm folded. A model file, or a map in tests.
#pragma once

#include <cstdint>
#include <map>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "embodied/core/status.h"

namespace ep::nets {

struct HostTensor {
  std::vector<uint64_t> shape;
  std::vector<float> data;
  uint64_t dim(size_t i) const { return i < shape.size() ? shape[i] : 0; }
};

class TensorSource {
 public:
  virtual ~TensorSource() = default;
  virtual bool has(std::string_view name) const = 0;
  // The tensor as fp32 (kNotFound naming the key when absent).
  virtual Expected<HostTensor> get(std::string_view name) const = 0;
  // Only the shape (cheap); kNotFound when absent.
  virtual Expected<std::vector<uint64_t>> shape(std::string_view name) const = 0;
  // Elements [first, first + out.size()) of the tensor in its stored (row-major) order, as fp32,
  // with no copy of the rest: large layers read their weights piece by piece with it. This
  // default reads the whole tensor through get(); kOutOfRange past its end.
  virtual Status read_range(std::string_view name, uint64_t first, std::span<float> out) const;
  // True when the tensors stay readable until the graph is built (a model file's do): weights
  // are then packed when uploaded (nets/weight_store.h). A source that may go away sooner (a
  // map assembled by a loader) has its weights packed at once.
  virtual bool persistent() const { return false; }

  // get() that also checks the shape, naming the tensor and both shapes on mismatch.
  Expected<HostTensor> get_shaped(std::string_view name, std::span<const uint64_t> expected) const;
  // The same check on the shape alone (no data read), for weights packed later.
  Status check_shape(std::string_view name, std::span<const uint64_t> expected) const;
};

// In-memory tensors, for tests and tools.
class MapTensorSource : public TensorSource {
 public:
  void put(std::string name, std::vector<uint64_t> shape, std::vector<float> data);
  bool has(std::string_view name) const override;
  Expected<HostTensor> get(std::string_view name) const override;
  Expected<std::vector<uint64_t>> shape(std::string_view name) const override;
  Status read_range(std::string_view name, uint64_t first, std::span<float> out) const override;

 private:
  std::map<std::string, HostTensor, std::less<>> tensors_;
};

std::string shape_string(std::span<const uint64_t> shape);

}  // namespace ep::nets
