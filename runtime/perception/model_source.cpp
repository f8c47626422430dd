#include "embodied/perception/model_source.h"

namespace ep::perception {

bool ModelTensorSource::has(std::string_view name) const { return file_.tensor(name).has_value(); }

Expected<nets::HostTensor> ModelTensorSource::get(std::string_view name) const {
  EP_ASSIGN_OR_RETURN(model::TensorView t, file_.tensor(name));
  nets::HostTensor h;
  h.shape.assign(t.dims().begin(), t.dims().end());
  h.data.resize(t.element_count());
  EP_RETURN_IF_ERROR(model::ModelFile::read_f32(t, h.data));
  file_.release_pages(t);  // the copy is what the networks pack; the file's pages can go
  return h;
}

Status ModelTensorSource::read_range(std::string_view name, uint64_t first, std::span<float> out) const {
  EP_ASSIGN_OR_RETURN(model::TensorView t, file_.tensor(name));
  const uint64_t elements = t.element_count();
  if (first > elements || out.size() > elements - first) {
    return Status::error(StatusCode::kOutOfRange, "tensor '%.*s': elements [%llu, +%zu) past its %llu", int(name.size()),
                         name.data(), static_cast<unsigned long long>(first), out.size(),
                         static_cast<unsigned long long>(elements));
  }
  const uint64_t size = model::dtype_size(t.dtype);
  model::TensorView part = t;
  part.ndim = 1;
  part.shape = {out.size()};
  part.offset = t.offset + first * size;
  part.bytes = out.size() * size;
  part.data = static_cast<const uint8_t*>(t.data) + first * size;
  EP_RETURN_IF_ERROR(model::ModelFile::read_f32(part, out));
  file_.release_pages(part);  // read once: the packed piece is what the graph uploads
  return Status::ok();
}

Expected<std::vector<uint64_t>> ModelTensorSource::shape(std::string_view name) const {
  EP_ASSIGN_OR_RETURN(model::TensorView t, file_.tensor(name));
  return std::vector<uint64_t>(t.dims().begin(), t.dims().end());
}

Expected<float> hyper_float_or(const model::ModelFile& m, const char* key, float fallback) {
  if (!m.hyper().find(key)) return fallback;
  EP_ASSIGN_OR_RETURN(double v, m.get_float(key));
  return static_cast<float>(v);
}

Expected<int64_t> hyper_int_or(const model::ModelFile& m, const char* key, int64_t fallback) {
  if (!m.hyper().find(key)) return fallback;
  return m.get_int(key);
}

}  // namespace ep::perception
