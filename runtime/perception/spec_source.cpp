#include "embodied/perception/spec_source.h"

#include "embodied/model/model_spec.h"

namespace ep::perception {

Expected<SpecTensorSource> SpecTensorSource::create(model::ModelKind kind, const model::HyperTable& hyper) {
  EP_ASSIGN_OR_RETURN(std::vector<model::TensorSpec> specs, model::expected_tensors(kind, hyper));
  SpecTensorSource s;
  for (model::TensorSpec& t : specs) s.shapes_[t.name] = std::move(t.shape);
  return s;
}

bool SpecTensorSource::has(std::string_view name) const { return shapes_.find(name) != shapes_.end(); }

Expected<nets::HostTensor> SpecTensorSource::get(std::string_view name) const {
  EP_ASSIGN_OR_RETURN(std::vector<uint64_t> s, shape(name));
  uint64_t n = 1;
  for (uint64_t d : s) n *= d;
  nets::HostTensor t;
  t.shape = std::move(s);
  t.data.assign(n, 0.f);
  return t;
}

Expected<std::vector<uint64_t>> SpecTensorSource::shape(std::string_view name) const {
  auto it = shapes_.find(name);
  if (it == shapes_.end()) {
    return Status::error(StatusCode::kNotFound, "no tensor '%.*s' in the model definition", static_cast<int>(name.size()),
                         name.data());
  }
  return it->second;
}

}  // namespace ep::perception
