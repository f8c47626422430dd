#include "embodied/perception/image_staging.h"

#include "embodied/ops/image_resize.h"
#include "embodied/ops/preprocess.h"

namespace ep::perception {

void ImageStaging::plan(vk::GraphBuilder& g, uint32_t size) {
  size_ = size;
  words_ = g.tensor("image staging", uint64_t(size) * size * 3, vk::MemoryCategory::kStaging);
}

Expected<vk::View> ImageStaging::record(vk::GraphBuilder& g, const std::array<float, 3>& mean,
                                        const std::array<float, 3>& std) const {
  ops::PreprocessParams pp;
  pp.height = pp.width = size_;
  for (int i = 0; i < 3; ++i) pp.mean[i] = mean[i], pp.std[i] = std[i];
  vk::View input = g.tensor("image input", pp.out_floats() * 4, vk::MemoryCategory::kActivations);
  EP_RETURN_IF_ERROR(ops::record_preprocess(g, pp, words_, input));
  return input;
}

Status ImageStaging::write(vk::Graph& graph, const FrameInput& f) const {
  auto* img = static_cast<uint8_t*>(graph.host_pointer(words_));
  if (!img) return Status(StatusCode::kInternal, "image staging is not host-visible");
  return ops::resize_bgr8({f.bgr, f.width, f.height, f.stride}, {img, size_, size_, size_ * 3});
}

}  // namespace ep::perception
