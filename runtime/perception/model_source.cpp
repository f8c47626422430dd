#include "embodied/perception/model_source.h"

namespace ep::perception {

bool ModelTensorSource::has(std::string_view name) const { return file_.tensor(name).has_value(); }

Expected<nets::HostTensor> ModelTensorSource::get(std::string_view name) const {
  EP_ASSIGN_OR_RETURN(model::TensorView t, file_.tensor(name));
  nets::HostTensor h;
  h.shape.assign(t.dims().begin(), t.dims().end());
  h.data.resize(t.element_count());
  EP_RETURN_IF_ERROR(model::ModelFile::read_f32(t, h.data));
  return h;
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
