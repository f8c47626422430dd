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

Status range_inside(std::string_view name, uint64_t elements, uint64_t first, uint64_t count) {
  if (first > elements || count > elements - first) {
    return Status::error(StatusCode::kOutOfRange, "tensor '%.*s': elements [%llu, +%llu) past its %llu",
                         static_cast<int>(name.size()), name.data(), static_cast<unsigned long long>(first),
                         static_cast<unsigned long long>(count), static_cast<unsigned long long>(elements));
  }
  return Status::ok();
}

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

Status TensorSource::read_range(std::string_view name, uint64_t first, std::span<float> out) const {
  EP_ASSIGN_OR_RETURN(HostTensor t, get(name));
  EP_RETURN_IF_ERROR(range_inside(name, t.data.size(), first, out.size()));
  std::copy_n(t.data.begin() + first, out.size(), out.begin());
  return Status::ok();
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

Status MapTensorSource::read_range(std::string_view name, uint64_t first, std::span<float> out) const {
  auto it = tensors_.find(name);
  if (it == tensors_.end()) {
    return Status::error(StatusCode::kNotFound, "no tensor '%.*s'", static_cast<int>(name.size()), name.data());
  }
  EP_RETURN_IF_ERROR(range_inside(name, it->second.data.size(), first, out.size()));
  std::copy_n(it->second.data.begin() + first, out.size(), out.begin());
  return Status::ok();
}

Expected<std::vector<uint64_t>> MapTensorSource::shape(std::string_view name) const {
  auto it = tensors_.find(name);
  if (it == tensors_.end()) {
    return Status::error(StatusCode::kNotFound, "no tensor '%.*s'", static_cast<int>(name.size()), name.data());
  }
  return it->second.shape;
}

}  // namespace ep::nets
