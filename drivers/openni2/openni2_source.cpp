#include "embodied/drivers/openni2/openni2_source.h"

#include <OpenNI.h>

#include <atomic>
#include <cmath>
#include <cstring>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "embodied/core/alloc_stats.h"
#include "embodied/core/log.h"

namespace ep::drivers {

namespace {

constexpr std::chrono::milliseconds kReopenFirst{100};
constexpr std::chrono::milliseconds kReopenMax{2000};

Status oni_error(StatusCode code, const char* uri, const char* what) {
  return Status::error(code, "%s: %s: %s", uri, what, openni::OpenNI::getExtendedError());
}

// OpenNI's initialise / shutdown are reference counted; one per source.
struct OniRuntime {
  Status start() {
    alloc::ScopeGuard driver(alloc::Scope::kDriver);
    if (openni::OpenNI::initialize() != openni::STATUS_OK)
      return Status::error(StatusCode::kUnavailable, "OpenNI2 did not initialise: %s", openni::OpenNI::getExtendedError());
    started = true;
    return Status::ok();
  }
  ~OniRuntime() {
    if (started) openni::OpenNI::shutdown();
  }
  bool started = false;
};

}  // namespace

struct OpenNi2Source::Impl : public openni::OpenNI::DeviceDisconnectedListener {
  OniRuntime runtime;
  openni::Device device;
  openni::VideoStream depth, colour;
  bool has_colour = false;
  bool registered = false;
  std::atomic<bool> disconnected{false};
  std::atomic<uint64_t> disconnect_count{0};
  std::string opened_uri;
  bool listening = false;
  bool open_ok = false;
  std::chrono::steady_clock::time_point next_attempt{};
  std::chrono::milliseconds backoff{kReopenFirst};
  openni::VideoFrameRef depth_frame, colour_frame;
  bool depth_fresh = false, colour_fresh = false;

  void onDeviceDisconnected(const openni::DeviceInfo* info) override {
    if (info && opened_uri == info->getUri()) {
      disconnected = true;
      ++disconnect_count;
    }
  }

  void teardown() {
    alloc::ScopeGuard driver(alloc::Scope::kDriver);
    depth_frame.release();
    colour_frame.release();
    depth.stop();
    colour.stop();
    depth.destroy();
    colour.destroy();
    if (device.isValid()) device.close();
    open_ok = false;
    depth_fresh = colour_fresh = false;
  }
};

OpenNi2Source::OpenNi2Source(std::string uri, OpenNi2Options options)
    : uri_(std::move(uri)), options_(std::move(options)), impl_(new Impl) {
  info_.uri = uri_;
  info_.kind = "openni2";
  info_.live = true;
}

OpenNi2Source::~OpenNi2Source() { close(); }

namespace {

// The supported mode closest to the wanted size / rate with the wanted pixel format.
bool pick_mode(const openni::VideoStream& s, openni::PixelFormat want_format, uint32_t w, uint32_t h, int fps,
               openni::VideoMode* out) {
  const openni::Array<openni::VideoMode>& modes = s.getSensorInfo().getSupportedVideoModes();
  long best = -1;
  for (int i = 0; i < modes.getSize(); ++i) {
    if (modes[i].getPixelFormat() != want_format) continue;
    const long cost = std::labs(long(modes[i].getResolutionX()) - long(w)) + std::labs(long(modes[i].getResolutionY()) - long(h)) +
                      std::labs(long(modes[i].getFps()) - long(fps));
    if (best < 0 || cost < best) {
      best = cost;
      *out = modes[i];
    }
  }
  return best >= 0;
}

Eigen::Matrix4d intrinsics_from_fov(const openni::VideoStream& s, uint32_t w, uint32_t h) {
  const double hfov = s.getHorizontalFieldOfView(), vfov = s.getVerticalFieldOfView();
  const double fx = hfov > 0 ? (w / 2.0) / std::tan(hfov / 2.0) : 525.0 * w / 640.0;
  const double fy = vfov > 0 ? (h / 2.0) / std::tan(vfov / 2.0) : fx;
  return pinhole(fx, fy, (w - 1) / 2.0, (h - 1) / 2.0);
}

}  // namespace

Status OpenNi2Source::open(const FrameCapacities& limits) {
  Impl& m = *impl_;
  if (!m.runtime.started) EP_RETURN_IF_ERROR(m.runtime.start());
  alloc::ScopeGuard driver(alloc::Scope::kDriver);
  if (!m.listening) {
    openni::OpenNI::addDeviceDisconnectedListener(&m);
    m.listening = true;
  }
  const char* want = options_.device_uri.empty() ? openni::ANY_DEVICE : options_.device_uri.c_str();
  if (m.device.open(want) != openni::STATUS_OK) {
    openni::Array<openni::DeviceInfo> list;
    openni::OpenNI::enumerateDevices(&list);
    if (list.getSize() == 0)
      return Status::error(StatusCode::kNotFound, "%s: no OpenNI2 device found (%s)", uri_.c_str(),
                           openni::OpenNI::getExtendedError());
    return oni_error(StatusCode::kNotFound, uri_.c_str(), "opening the device");
  }
  m.opened_uri = m.device.getDeviceInfo().getUri();
  if (!m.device.hasSensor(openni::SENSOR_DEPTH)) {
    m.teardown();
    return Status::error(StatusCode::kUnsupported, "%s: the device %s has no depth sensor", uri_.c_str(), m.opened_uri.c_str());
  }
  if (m.depth.create(m.device, openni::SENSOR_DEPTH) != openni::STATUS_OK) {
    m.teardown();
    return oni_error(StatusCode::kUnavailable, uri_.c_str(), "creating the depth stream");
  }
  openni::VideoMode mode;
  float shift = 1000.f;
  if (pick_mode(m.depth, openni::PIXEL_FORMAT_DEPTH_1_MM, options_.width, options_.height, options_.fps, &mode)) {
    shift = 1000.f;
  } else if (pick_mode(m.depth, openni::PIXEL_FORMAT_DEPTH_100_UM, options_.width, options_.height, options_.fps, &mode)) {
    shift = 10000.f;
  } else {
    m.teardown();
    return Status::error(StatusCode::kUnsupported, "%s: the depth sensor offers no 1 mm or 100 um mode", uri_.c_str());
  }
  if (m.depth.setVideoMode(mode) != openni::STATUS_OK) {
    m.teardown();
    return oni_error(StatusCode::kUnsupported, uri_.c_str(), "setting the depth mode");
  }
  m.depth.setMirroringEnabled(false);
  m.has_colour = options_.colour && m.device.hasSensor(openni::SENSOR_COLOR) &&
                 m.colour.create(m.device, openni::SENSOR_COLOR) == openni::STATUS_OK;
  if (m.has_colour) {
    openni::VideoMode cmode;
    if (!pick_mode(m.colour, openni::PIXEL_FORMAT_RGB888, options_.width, options_.height, options_.fps, &cmode) ||
        m.colour.setVideoMode(cmode) != openni::STATUS_OK) {
      EP_LOG_WARNING("%s: colour sensor has no RGB888 mode; depth only", uri_.c_str());
      m.colour.destroy();
      m.has_colour = false;
    } else {
      m.colour.setMirroringEnabled(false);
    }
  }
  m.registered = false;
  if (m.has_colour && options_.registration &&
      m.device.isImageRegistrationModeSupported(openni::IMAGE_REGISTRATION_DEPTH_TO_COLOR)) {
    m.registered = m.device.setImageRegistrationMode(openni::IMAGE_REGISTRATION_DEPTH_TO_COLOR) == openni::STATUS_OK;
  }
  if (m.has_colour) m.device.setDepthColorSyncEnabled(true);
  if (m.depth.start() != openni::STATUS_OK || (m.has_colour && m.colour.start() != openni::STATUS_OK)) {
    m.teardown();
    return oni_error(StatusCode::kUnavailable, uri_.c_str(), "starting the streams");
  }
  const openni::VideoMode dm = m.depth.getVideoMode();
  info_.depth_width = uint32_t(dm.getResolutionX());
  info_.depth_height = uint32_t(dm.getResolutionY());
  if (m.has_colour) {
    const openni::VideoMode cm = m.colour.getVideoMode();
    info_.colour_width = uint32_t(cm.getResolutionX());
    info_.colour_height = uint32_t(cm.getResolutionY());
  }
  info_.depth_shift = shift;
  info_.scene_name = m.device.getDeviceInfo().getName();
  if (info_.colour_width > limits.colour_width || info_.colour_height > limits.colour_height ||
      info_.depth_width > limits.depth_width || info_.depth_height > limits.depth_height) {
    m.teardown();
    return Status::error(StatusCode::kCapacityExceeded, "%s: the device gives colour %ux%u and depth %ux%u; capacities %ux%u and %ux%u",
                         uri_.c_str(), info_.colour_width, info_.colour_height, info_.depth_width, info_.depth_height,
                         limits.colour_width, limits.colour_height, limits.depth_width, limits.depth_height);
  }
  m.disconnected = false;
  m.open_ok = true;
  m.backoff = kReopenFirst;
  return Status::ok();
}

void OpenNi2Source::close() {
  if (!impl_) return;
  impl_->teardown();
  if (impl_->listening) {
    openni::OpenNI::removeDeviceDisconnectedListener(impl_.get());
    impl_->listening = false;
  }
}

bool OpenNi2Source::registration_enabled() const { return impl_->registered; }
bool OpenNi2Source::mirroring_enabled() const {
  return impl_->open_ok && (impl_->depth.getMirroringEnabled() || (impl_->has_colour && impl_->colour.getMirroringEnabled()));
}
uint64_t OpenNi2Source::disconnects() const { return impl_->disconnect_count.load(); }

Status OpenNi2Source::next(Frame& frame, std::chrono::milliseconds timeout) {
  Impl& m = *impl_;
  const auto now = std::chrono::steady_clock::now();
  if (m.disconnected && m.open_ok) {
    EP_LOG_WARNING("%s: device %s disconnected; reopening with back-off", uri_.c_str(), m.opened_uri.c_str());
    m.teardown();
    m.next_attempt = now + m.backoff;
    return Status::error(StatusCode::kUnavailable, "%s: device %s disconnected", uri_.c_str(), m.opened_uri.c_str());
  }
  if (!m.open_ok) {
    if (now < m.next_attempt)
      return Status::error(StatusCode::kUnavailable, "%s: disconnected; next reopen attempt in %lld ms", uri_.c_str(),
                           (long long)std::chrono::duration_cast<std::chrono::milliseconds>(m.next_attempt - now).count());
    FrameCapacities caps{info_.colour_width, info_.colour_height, info_.depth_width, info_.depth_height, 0};
    const Status s = open(caps);
    if (!s.is_ok()) {
      m.next_attempt = now + m.backoff;
      m.backoff = std::min(m.backoff * 2, kReopenMax);
      return Status::error(StatusCode::kUnavailable, "%s: reopening failed: %s", uri_.c_str(), s.message());
    }
    EP_LOG_WARNING("%s: device reopened", uri_.c_str());
  }
  const auto deadline = now + timeout;
  alloc::ScopeGuard driver(alloc::Scope::kDriver);
  for (;;) {
    if (m.depth_fresh && (!m.has_colour || m.colour_fresh)) {
      const double td = m.depth_frame.getTimestamp() * 1e-6;
      if (m.has_colour) {
        const double tc = m.colour_frame.getTimestamp() * 1e-6;
        if (std::abs(td - tc) > options_.max_skew_s) {
          // Wait for the successor of the older one.
          if (td < tc) m.depth_fresh = false;
          else m.colour_fresh = false;
          continue;
        }
      }
      break;
    }
    if (m.disconnected) return next(frame, timeout);
    const int left = int(std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now()).count());
    if (left <= 0) return Status::error(StatusCode::kTimeout, "%s: no frame within %lld ms", uri_.c_str(), (long long)timeout.count());
    openni::VideoStream* streams[2] = {&m.depth, &m.colour};
    int ready = -1;
    const openni::Status w = openni::OpenNI::waitForAnyStream(streams, m.has_colour ? 2 : 1, &ready, left);
    if (w == openni::STATUS_TIME_OUT) continue;
    if (w != openni::STATUS_OK || ready < 0) return oni_error(StatusCode::kUnavailable, uri_.c_str(), "waiting for frames");
    if (ready == 0) {
      if (m.depth.readFrame(&m.depth_frame) != openni::STATUS_OK) return oni_error(StatusCode::kCorruptData, uri_.c_str(), "reading depth");
      m.depth_fresh = true;
    } else {
      if (m.colour.readFrame(&m.colour_frame) != openni::STATUS_OK) return oni_error(StatusCode::kCorruptData, uri_.c_str(), "reading colour");
      m.colour_fresh = true;
    }
  }
  m.depth_fresh = m.colour_fresh = false;
  // Depth: 16-bit units, row by row.
  const openni::VideoFrameRef& d = m.depth_frame;
  if (uint32_t(d.getWidth()) != info_.depth_width || uint32_t(d.getHeight()) != info_.depth_height || !d.getData() ||
      d.getStrideInBytes() < d.getWidth() * 2 || d.getDataSize() < d.getStrideInBytes() * d.getHeight())
    return Status::error(StatusCode::kCorruptData, "%s: depth frame %d is %dx%d (%d bytes), %ux%u expected", uri_.c_str(),
                         d.getFrameIndex(), d.getWidth(), d.getHeight(), d.getDataSize(), info_.depth_width, info_.depth_height);
  EP_RETURN_IF_ERROR(frame.set_depth_size(info_.depth_width, info_.depth_height));
  for (uint32_t y = 0; y < info_.depth_height; ++y)
    std::memcpy(frame.depth() + size_t(y) * info_.depth_width,
                static_cast<const uint8_t*>(d.getData()) + size_t(y) * d.getStrideInBytes(), size_t(info_.depth_width) * 2);
  frame.colour_width = frame.colour_height = 0;
  if (m.has_colour) {
    const openni::VideoFrameRef& c = m.colour_frame;
    if (uint32_t(c.getWidth()) != info_.colour_width || uint32_t(c.getHeight()) != info_.colour_height || !c.getData() ||
        c.getStrideInBytes() < c.getWidth() * 3 || c.getDataSize() < c.getStrideInBytes() * c.getHeight())
      return Status::error(StatusCode::kCorruptData, "%s: colour frame %d is %dx%d, %ux%u expected", uri_.c_str(),
                           c.getFrameIndex(), c.getWidth(), c.getHeight(), info_.colour_width, info_.colour_height);
    EP_RETURN_IF_ERROR(frame.set_colour_size(info_.colour_width, info_.colour_height));
    alloc::ScopeGuard codec(alloc::Scope::kCodec);
    try {
      const cv::Mat rgb(int(info_.colour_height), int(info_.colour_width), CV_8UC3, const_cast<void*>(c.getData()),
                        size_t(c.getStrideInBytes()));
      cv::Mat bgr(int(info_.colour_height), int(info_.colour_width), CV_8UC3, frame.colour());
      cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
    } catch (const cv::Exception& e) {
      return Status::error(StatusCode::kInternal, "%s: colour conversion: %s", uri_.c_str(), e.what());
    }
    frame.cam2img = intrinsics_from_fov(m.colour, info_.colour_width, info_.colour_height);
  }
  frame.depth_cam2img = m.registered ? frame.cam2img : intrinsics_from_fov(m.depth, info_.depth_width, info_.depth_height);
  if (!m.has_colour) frame.cam2img = frame.depth_cam2img;
  frame.depth_shift = info_.depth_shift;
  frame.timestamp = d.getTimestamp() * 1e-6;
  frame.index = uint64_t(d.getFrameIndex());
  frame.axis_align = Eigen::Matrix4d::Identity();
  frame.has_points = false;
  frame.point_count = 0;
  frame.clear_pose();
  return Status::ok();
}

Expected<std::unique_ptr<FrameSource>> make_openni2_source(const SourceUri& u, const SourceOptions&) {
  EP_RETURN_IF_ERROR(u.check_keys({"width", "height", "fps", "registration", "colour", "max_skew_ms"}));
  OpenNi2Options o;
  o.device_uri = u.path;
  EP_ASSIGN_OR_RETURN(long long w, u.int_param("width", 640, 16, 8192));
  EP_ASSIGN_OR_RETURN(long long h, u.int_param("height", 480, 16, 8192));
  EP_ASSIGN_OR_RETURN(long long fps, u.int_param("fps", 30, 1, 1000));
  EP_ASSIGN_OR_RETURN(o.registration, u.bool_param("registration", true));
  EP_ASSIGN_OR_RETURN(o.colour, u.bool_param("colour", true));
  EP_ASSIGN_OR_RETURN(double skew, u.double_param("max_skew_ms", 34));
  o.width = uint32_t(w);
  o.height = uint32_t(h);
  o.fps = int(fps);
  o.max_skew_s = skew / 1000.0;
  return std::unique_ptr<FrameSource>(new OpenNi2Source(u.text, std::move(o)));
}

Expected<std::vector<OpenNi2DeviceDescription>> list_openni2_devices() {
  OniRuntime rt;
  EP_RETURN_IF_ERROR(rt.start());
  openni::Array<openni::DeviceInfo> list;
  openni::OpenNI::enumerateDevices(&list);
  std::vector<OpenNi2DeviceDescription> out;
  for (int i = 0; i < list.getSize(); ++i) out.push_back({list[i].getUri(), list[i].getName(), list[i].getVendor()});
  return out;
}

}  // namespace ep::drivers
