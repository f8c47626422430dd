// A TensorSource over a validated model file (runtime/model): the networks load their weights
// from it by official key name, fp16 tensors converted to fp32.
#pragma once

#include "embodied/model/model_file.h"
#include "embodied/nets/tensor_source.h"

namespace ep::perception {

class ModelTensorSource : public nets::TensorSource {
 public:
  explicit ModelTensorSource(const model::ModelFile& file) : file_(file) {}
  // Reads release their own pages, but a page fault maps the file's neighbouring pages too (the
  // kernel's fault-around): the kernels read in strided ranges left ~160 MiB of the occupancy
  // model mapped. Once the networks are loaded, the whole file's pages go.
  ~ModelTensorSource() override { file_.release_pages(); }
  ModelTensorSource(const ModelTensorSource&) = delete;
  ModelTensorSource& operator=(const ModelTensorSource&) = delete;
  bool has(std::string_view name) const override;
  Expected<nets::HostTensor> get(std::string_view name) const override;
  Expected<std::vector<uint64_t>> shape(std::string_view name) const override;
  // Straight from the mapped file; the range's pages are released after it (as get()'s are).
  Status read_range(std::string_view name, uint64_t first, std::span<float> out) const override;
  // The pipelines keep it (and the file) alive until their graph is built.
  bool persistent() const override { return true; }

 private:
  const model::ModelFile& file_;
};

// A hyper-parameter of the model file, or `fallback` when the file does not have it.
Expected<float> hyper_float_or(const model::ModelFile& m, const char* key, float fallback);
Expected<int64_t> hyper_int_or(const model::ModelFile& m, const char* key, int64_t fallback);

}  // namespace ep::perception
