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

namespace {

Status shape_matches(std::string_view name, std::span<const uint64_t> got, std::span<const uint64_t> expected) {
  if (got.size() != expected.size() || !std::equal(got.begin(), got.end(), expected.begin())) {
    return Status::error(StatusCode::kInvalidArgument, "tensor '%.*s' has shape %s, expected %s",
                         static_cast<int>(name.size()), name.data(), shape_string(got).c_str(),
                         shape_string(expected).c_str());
  }
  return Status::ok();
}

}  // namespace

Expected<HostTensor> TensorSource::get_shaped(std::string_view name, std::span<const uint64_t> expected) const {
  EP_ASSIGN_OR_RETURN(HostTensor t, get(name));
  EP_RETURN_IF_ERROR(shape_matches(name, t.shape, expected));
  return t;
}

Status TensorSource::check_shape(std::string_view name, std::span<const uint64_t> expected) const {
  EP_ASSIGN_OR_RETURN(std::vector<uint64_t> got, shape(name));
  return shape_matches(name, got, expected);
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
