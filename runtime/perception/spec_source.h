// A TensorSource that knows only the shapes a model's hyper-parameters imply
// (model/model_spec.h), its data zeros: what dry-run planning (OccupancyPredictor::plan) loads
// the networks from when the weights are not at hand or do not fit.
#pragma once

#include <map>
#include <string>
#include <vector>

#include "embodied/model/hyper_table.h"
#include "embodied/model/model_kind.h"
#include "embodied/nets/tensor_source.h"

namespace ep::perception {

class SpecTensorSource : public nets::TensorSource {
 public:
  static Expected<SpecTensorSource> create(model::ModelKind kind, const model::HyperTable& hyper);
  bool has(std::string_view name) const override;
  Expected<nets::HostTensor> get(std::string_view name) const override;  // zeros
  Expected<std::vector<uint64_t>> shape(std::string_view name) const override;

 private:
  std::map<std::string, std::vector<uint64_t>, std::less<>> shapes_;
};

}  // namespace ep::perception
