#include "embodied/nets/tensor_source.h"

#include <algorithm>

namespace ep::nets {

std::string shape_string(std::span<const uint64_t> shape) {
  std::string s = "[";
  for (size_t i = 0; i < shape.size(); ++i) {
    if (i) s += ", ";
    s += std::to_string(shape[i]);
  }
  return s + "]";
}

Expected<HostTensor> TensorSource::get_shaped(std::string_view name, std::span<const uint64_t> expected) const {
  EP_ASSIGN_OR_RETURN(HostTensor t, get(name));
  if (t.shape.size() != expected.size() || !std::equal(t.shape.begin(), t.shape.end(), expected.begin())) {
    return Status::error(StatusCode::kInvalidArgument, "tensor '%.*s' has shape %s, expected %s",
                         static_cast<int>(name.size()), name.data(), shape_string(t.shape).c_str(),
                         shape_string(expected).c_str());
  }
  return t;
}

void MapTensorSource::put(std::string name, std::vector<uint64_t> shape, std::vector<float> data) {
  tensors_[std::move(name)] = HostTensor{std::move(shape), std::move(data)};
}

bool MapTensorSource::has(std::string_view name) const { return tensors_.find(name) != tensors_.end(); }

Expected<HostTensor> MapTensorSource::get(std::string_view name) const {
  auto it = tensors_.find(name);
  if (it == tensors_.end()) {
    return Status::error(StatusCode::kNotFound, "no tensor '%.*s'", static_cast<int>(name.size()), name.data());
  }
  return it->second;
}

Expected<std::vector<uint64_t>> MapTensorSource::shape(std::string_view name) const {
  auto it = tensors_.find(name);
  if (it == tensors_.end()) {
    return Status::error(StatusCode::kNotFound, "no tensor '%.*s'", static_cast<int>(name.size()), name.data());
  }
  return it->second.shape;
}

}  // namespace ep::nets
