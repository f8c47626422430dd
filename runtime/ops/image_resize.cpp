#include "embodied/ops/image_resize.h"

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "embodied/core/alloc_stats.h"

namespace ep::ops {
namespace {

Status check(const char* what, const uint8_t* data, uint32_t width, uint32_t height, size_t stride) {
  if (!data || width == 0 || height == 0) {
    return Status::error(StatusCode::kInvalidArgument, "resize_bgr8: empty %s image (%ux%u)", what, width, height);
  }
  if (width > (1u << 20) || height > (1u << 20)) {
    return Status::error(StatusCode::kOutOfRange, "resize_bgr8: %s image %ux%u too large", what, width, height);
  }
  if (stride < size_t(width) * 3) {
    return Status::error(StatusCode::kInvalidArgument, "resize_bgr8: %s stride %zu below width * 3 = %u", what, stride, width * 3);
  }
  return Status::ok();
}

}  // namespace

Status resize_bgr8(const ConstImageBgr8& src, const ImageBgr8& dst) {
  EP_RETURN_IF_ERROR(check("source", src.data, src.width, src.height, src.stride));
  EP_RETURN_IF_ERROR(check("destination", dst.data, dst.width, dst.height, dst.stride));
  const uint8_t* src_end = src.data + (src.height - 1) * src.stride + src.width * 3;
  const uint8_t* dst_end = dst.data + (dst.height - 1) * dst.stride + dst.width * 3;
  if (src.data < dst_end && dst.data < src_end) return Status(StatusCode::kInvalidArgument, "resize_bgr8: source and destination overlap");
  alloc::ScopeGuard codec(alloc::Scope::kCodec);
  try {
    // Mat headers over the caller's memory: a 2-D header keeps its sizes inline, no allocation.
    const cv::Mat in(int(src.height), int(src.width), CV_8UC3, const_cast<uint8_t*>(src.data), src.stride);
    cv::Mat out(int(dst.height), int(dst.width), CV_8UC3, dst.data, dst.stride);
    cv::resize(in, out, out.size(), 0, 0, cv::INTER_LINEAR);
    // cv::resize reuses `out` when size and type match; anything else would be a silent copy.
    if (out.data != dst.data) return Status(StatusCode::kInternal, "resize_bgr8: OpenCV replaced the destination buffer");
  } catch (const cv::Exception& e) {
    return Status::error(StatusCode::kInternal, "resize_bgr8: OpenCV: %s", e.what());
  } catch (...) {
    return Status(StatusCode::kInternal, "resize_bgr8: OpenCV threw");
  }
  return Status::ok();
}

}  // namespace ep::ops
