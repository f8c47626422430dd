#include "embodied/drivers/libcamera/libcamera_source.h"

#include <libcamera/version.h>

#define EP_LIBCAMERA_API_00X (LIBCAMERA_VERSION_MAJOR == 0 && LIBCAMERA_VERSION_MINOR == 0)

#if EP_LIBCAMERA_API_00X
#include <libcamera/camera.h>
#include <libcamera/camera_manager.h>
#include <libcamera/formats.h>
#include <libcamera/framebuffer.h>
#include <libcamera/framebuffer_allocator.h>
#include <libcamera/request.h>
#include <libcamera/stream.h>
#include <sys/mman.h>

#include <condition_variable>
#include <mutex>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#endif

#include <cstdio>
#include <cstdlib>
#include <cstring>

#include "embodied/core/alloc_stats.h"
#include "embodied/core/log.h"

namespace ep::drivers {

const char* libcamera_build_version() {
  static char v[32];
  std::snprintf(v, sizeof v, "%d.%d.%d", LIBCAMERA_VERSION_MAJOR, LIBCAMERA_VERSION_MINOR, LIBCAMERA_VERSION_PATCH);
  return v;
}

#if EP_LIBCAMERA_API_00X

namespace {

// libcamera allows one CameraManager per process: every user shares it.
Expected<std::shared_ptr<libcamera::CameraManager>> shared_manager() {
  static std::mutex mutex;
  static std::weak_ptr<libcamera::CameraManager> weak;
  std::lock_guard<std::mutex> lock(mutex);
  if (auto m = weak.lock()) return m;
  alloc::ScopeGuard driver(alloc::Scope::kDriver);
  // libcamera logs every pipeline probe at INFO/WARN; keep errors only unless the user chose.
  setenv("LIBCAMERA_LOG_LEVELS", "*:ERROR", 0);
  auto m = std::shared_ptr<libcamera::CameraManager>(new libcamera::CameraManager(), [](libcamera::CameraManager* p) {
    p->stop();
    delete p;
  });
  const int r = m->start();
  if (r < 0) return Status::error(StatusCode::kUnavailable, "libcamera: the camera manager did not start (%s)", std::strerror(-r));
  weak = m;
  return m;
}

}  // namespace

struct LibcameraSource::Impl {
  static constexpr uint32_t kMaxBuffers = 8;
  std::shared_ptr<libcamera::CameraManager> manager;
  std::shared_ptr<libcamera::Camera> camera;
  std::unique_ptr<libcamera::CameraConfiguration> config;
  std::unique_ptr<libcamera::FrameBufferAllocator> allocator;
  libcamera::Stream* stream = nullptr;
  std::vector<std::unique_ptr<libcamera::Request>> requests;
  struct Mapping {
    void* addr = nullptr;
    size_t length = 0;
    size_t offset = 0;
  };
  std::vector<Mapping> maps;  // per request, in request order
  bool acquired = false, started = false;
  uint32_t width = 0, height = 0, stride = 0;
  libcamera::PixelFormat format;
  // Completed requests, from libcamera's thread to next(): a fixed ring of request indices.
  std::mutex mutex;
  std::condition_variable done;
  uint32_t ring[kMaxBuffers] = {};
  uint32_t head = 0, count = 0;
  bool disconnected = false;
  uint64_t delivered = 0;

  void on_completed(libcamera::Request* r) {
    std::lock_guard<std::mutex> lock(mutex);
    if (count < kMaxBuffers) {
      ring[(head + count) % kMaxBuffers] = uint32_t(r->cookie());
      ++count;
    }
    done.notify_one();
  }
  void on_disconnected() {
    std::lock_guard<std::mutex> lock(mutex);
    disconnected = true;
    done.notify_all();
  }
  void teardown() {
    alloc::ScopeGuard driver(alloc::Scope::kDriver);
    if (camera) {
      if (started) camera->stop();
      camera->requestCompleted.disconnect(this);
      camera->disconnected.disconnect(this);
    }
    started = false;
    for (Mapping& m : maps)
      if (m.addr) munmap(m.addr, m.length);
    maps.clear();
    requests.clear();
    allocator.reset();
    if (camera && acquired) camera->release();
    acquired = false;
    camera.reset();
    config.reset();
  }
};

LibcameraSource::LibcameraSource(std::string uri, LibcameraOptions options)
    : uri_(std::move(uri)), options_(std::move(options)), impl_(new Impl) {
  info_.uri = uri_;
  info_.kind = "libcamera";
  info_.live = true;
}

LibcameraSource::~LibcameraSource() { close(); }

void LibcameraSource::close() {
  if (impl_) impl_->teardown();
}

Status LibcameraSource::open(const FrameCapacities& limits) {
  using namespace libcamera;
  Impl& m = *impl_;
  EP_ASSIGN_OR_RETURN(m.manager, shared_manager());
  alloc::ScopeGuard driver(alloc::Scope::kDriver);
  const auto cameras = m.manager->cameras();
  if (cameras.empty())
    return Status::error(StatusCode::kNotFound, "%s: libcamera %s sees no camera (no /dev/media* pipeline matched)",
                         uri_.c_str(), libcamera_build_version());
  m.camera = options_.camera_id.empty() ? cameras.front() : m.manager->get(options_.camera_id);
  if (!m.camera) {
    std::string ids;
    for (const auto& c : cameras) ids += (ids.empty() ? "" : ", ") + c->id();
    return Status::error(StatusCode::kNotFound, "%s: no camera '%s' (cameras: %s)", uri_.c_str(), options_.camera_id.c_str(),
                         ids.c_str());
  }
  if (m.camera->acquire() < 0) {
    m.camera.reset();
    return Status::error(StatusCode::kUnavailable, "%s: camera %s is in use", uri_.c_str(), options_.camera_id.c_str());
  }
  m.acquired = true;
  m.config = m.camera->generateConfiguration({StreamRole::Viewfinder});
  if (!m.config || m.config->empty()) {
    m.teardown();
    return Status::error(StatusCode::kUnsupported, "%s: the camera gives no viewfinder configuration", uri_.c_str());
  }
  StreamConfiguration& sc = m.config->at(0);
  sc.pixelFormat = formats::RGB888;  // DRM RGB888 is B, G, R in memory: OpenCV's BGR
  sc.size = Size(options_.width, options_.height);
  sc.bufferCount = std::min<uint32_t>(options_.buffers, Impl::kMaxBuffers);
  if (m.config->validate() == CameraConfiguration::Invalid || m.camera->configure(m.config.get()) < 0) {
    m.teardown();
    return Status::error(StatusCode::kUnsupported, "%s: the camera refused %ux%u", uri_.c_str(), options_.width, options_.height);
  }
  if (sc.pixelFormat != formats::RGB888 && sc.pixelFormat != formats::BGR888 && sc.pixelFormat != formats::YUYV) {
    const std::string f = sc.pixelFormat.toString();
    m.teardown();
    return Status::error(StatusCode::kUnsupported, "%s: the camera offers %s; RGB888, BGR888 or YUYV is needed", uri_.c_str(), f.c_str());
  }
  m.format = sc.pixelFormat;
  m.width = sc.size.width;
  m.height = sc.size.height;
  m.stride = sc.stride;
  m.stream = sc.stream();
  if (m.width > limits.colour_width || m.height > limits.colour_height) {
    m.teardown();
    return Status::error(StatusCode::kCapacityExceeded, "%s: frames are %ux%u, the capacity %ux%u", uri_.c_str(), m.width,
                         m.height, limits.colour_width, limits.colour_height);
  }
  m.allocator = std::make_unique<FrameBufferAllocator>(m.camera);
  if (m.allocator->allocate(m.stream) < 0) {
    m.teardown();
    return Status::error(StatusCode::kOutOfMemory, "%s: buffer allocation failed", uri_.c_str());
  }
  const auto& buffers = m.allocator->buffers(m.stream);
  for (size_t i = 0; i < buffers.size() && i < Impl::kMaxBuffers; ++i) {
    std::unique_ptr<Request> r = m.camera->createRequest(i);
    const FrameBuffer::Plane& plane = buffers[i]->planes().front();
    const size_t offset = plane.offset == FrameBuffer::Plane::kInvalidOffset ? 0 : plane.offset;
    void* addr = mmap(nullptr, offset + plane.length, PROT_READ, MAP_SHARED, plane.fd.get(), 0);
    if (!r || r->addBuffer(m.stream, buffers[i].get()) < 0 || addr == MAP_FAILED) {
      m.teardown();
      return Status::error(StatusCode::kUnavailable, "%s: setting up request %zu failed", uri_.c_str(), i);
    }
    m.maps.push_back({addr, offset + plane.length, offset});
    m.requests.push_back(std::move(r));
  }
  m.camera->requestCompleted.connect(&m, &Impl::on_completed);
  m.camera->disconnected.connect(&m, &Impl::on_disconnected);
  if (m.camera->start() < 0) {
    m.teardown();
    return Status::error(StatusCode::kUnavailable, "%s: the camera did not start", uri_.c_str());
  }
  m.started = true;
  for (auto& r : m.requests) m.camera->queueRequest(r.get());
  info_.colour_width = m.width;
  info_.colour_height = m.height;
  info_.scene_name = m.camera->id();
  return Status::ok();
}

Status LibcameraSource::next(Frame& frame, std::chrono::milliseconds timeout) {
  Impl& m = *impl_;
  if (!m.started) return Status::error(StatusCode::kUnavailable, "%s: not streaming", uri_.c_str());
  uint32_t index;
  {
    std::unique_lock<std::mutex> lock(m.mutex);
    if (!m.done.wait_for(lock, timeout, [&] { return m.count > 0 || m.disconnected; }))
      return Status::error(StatusCode::kTimeout, "%s: no frame within %lld ms", uri_.c_str(), (long long)timeout.count());
    if (m.disconnected) return Status::error(StatusCode::kUnavailable, "%s: the camera was disconnected", uri_.c_str());
    index = m.ring[m.head];
    m.head = (m.head + 1) % Impl::kMaxBuffers;
    --m.count;
  }
  libcamera::Request* r = m.requests[index].get();
  Status s;
  if (r->status() != libcamera::Request::RequestComplete) {
    s = Status::error(StatusCode::kCorruptData, "%s: request %u was cancelled", uri_.c_str(), index);
  } else {
    const libcamera::FrameBuffer* fb = r->buffers().begin()->second;
    s = frame.set_colour_size(m.width, m.height);
    if (s.is_ok()) {
      alloc::ScopeGuard codec(alloc::Scope::kCodec);
      try {
        const uint8_t* src = static_cast<const uint8_t*>(m.maps[index].addr) + m.maps[index].offset;
        cv::Mat dst(int(m.height), int(m.width), CV_8UC3, frame.colour());
        if (m.format == libcamera::formats::YUYV)
          cv::cvtColor(cv::Mat(int(m.height), int(m.width), CV_8UC2, const_cast<uint8_t*>(src), m.stride), dst, cv::COLOR_YUV2BGR_YUYV);
        else if (m.format == libcamera::formats::BGR888)
          cv::cvtColor(cv::Mat(int(m.height), int(m.width), CV_8UC3, const_cast<uint8_t*>(src), m.stride), dst, cv::COLOR_RGB2BGR);
        else
          cv::Mat(int(m.height), int(m.width), CV_8UC3, const_cast<uint8_t*>(src), m.stride).copyTo(dst);
      } catch (const cv::Exception& e) {
        s = Status::error(StatusCode::kInternal, "%s: conversion: %s", uri_.c_str(), e.what());
      }
      frame.timestamp = double(fb->metadata().timestamp) * 1e-9;
    }
  }
  {
    alloc::ScopeGuard driver(alloc::Scope::kDriver);
    r->reuse(libcamera::Request::ReuseBuffers);
    m.camera->queueRequest(r);
  }
  EP_RETURN_IF_ERROR(s);
  frame.depth_width = frame.depth_height = 0;
  const double f = 525.0 * m.width / 640.0;  // libcamera 0.0.x reports no intrinsics
  frame.cam2img = pinhole(f, f, (m.width - 1) / 2.0, (m.height - 1) / 2.0);
  frame.depth_cam2img = frame.cam2img;
  frame.index = m.delivered++;
  frame.axis_align = Eigen::Matrix4d::Identity();
  frame.has_points = false;
  frame.point_count = 0;
  frame.clear_pose();
  return Status::ok();
}

Expected<std::vector<std::string>> list_libcamera_cameras() {
  EP_ASSIGN_OR_RETURN(auto manager, shared_manager());
  std::vector<std::string> ids;
  for (const auto& c : manager->cameras()) ids.push_back(c->id());
  return ids;
}

#else  // another libcamera API

struct LibcameraSource::Impl {};
LibcameraSource::LibcameraSource(std::string uri, LibcameraOptions options) : uri_(std::move(uri)), options_(std::move(options)) {
  info_.uri = uri_;
  info_.kind = "libcamera";
  info_.live = true;
}
LibcameraSource::~LibcameraSource() = default;
void LibcameraSource::close() {}
Status LibcameraSource::open(const FrameCapacities&) {
  return Status::error(StatusCode::kUnsupported, "%s: built against libcamera %s; this driver supports the 0.0.x API",
                       uri_.c_str(), libcamera_build_version());
}
Status LibcameraSource::next(Frame&, std::chrono::milliseconds) {
  return Status::error(StatusCode::kUnsupported, "%s: libcamera driver unavailable", uri_.c_str());
}
Expected<std::vector<std::string>> list_libcamera_cameras() {
  return Status::error(StatusCode::kUnsupported, "libcamera %s: unsupported API version", libcamera_build_version());
}

#endif

Expected<std::unique_ptr<FrameSource>> make_libcamera_source(const SourceUri& u, const SourceOptions&) {
  EP_RETURN_IF_ERROR(u.check_keys({"width", "height", "buffers"}));
  LibcameraOptions o;
  o.camera_id = u.path;
  EP_ASSIGN_OR_RETURN(long long w, u.int_param("width", 640, 16, 8192));
  EP_ASSIGN_OR_RETURN(long long h, u.int_param("height", 480, 16, 8192));
  EP_ASSIGN_OR_RETURN(long long b, u.int_param("buffers", 4, 2, 8));
  o.width = uint32_t(w);
  o.height = uint32_t(h);
  o.buffers = uint32_t(b);
  return std::unique_ptr<FrameSource>(new LibcameraSource(u.text, std::move(o)));
}

}  // namespace ep::drivers
