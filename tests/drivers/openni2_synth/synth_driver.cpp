// A synthetic OpenNI2 device driver for tests ("synth://0"): a depth and a colour sensor that
// produce constant frames on their own threads, depth-to-colour registration support,
// mirroring on by default (the source must switch it off), and a control entry point through
// which a test injects disconnects, reconnects and pauses (timeouts).
//
// OpenNI2 loads it from <dir of libOpenNI2.so.0>/OpenNI2/Drivers/: the tests put a copy of the
// library and this driver in a private folder found through LD_LIBRARY_PATH.
#include <atomic>
#include <chrono>
#include <cstring>
#include <mutex>
#include <thread>

// XnLib.h, which defines these for the shipped drivers, is not part of the -dev package.
#define XN_NEW(type, arg) new type(arg)
#define XN_DELETE(p) delete (p)
#include <Driver/OniDriverAPI.h>

namespace {

constexpr int kWidth = 160, kHeight = 120, kFps = 100;
constexpr uint16_t kDepthMm = 1500;
constexpr OniRGB888Pixel kColour = {200, 100, 50};  // r, g, b

struct Shared {
  std::atomic<bool> connected{true};
  std::atomic<bool> paused{false};
  std::atomic<int> opens{0};
  std::atomic<int> registration{ONI_IMAGE_REGISTRATION_OFF};
  std::atomic<int> depth_mirroring{1};
};
Shared g_state;

class SynthStream : public oni::driver::StreamBase {
 public:
  explicit SynthStream(OniSensorType type) : type_(type) {
    mode_.pixelFormat = type == ONI_SENSOR_DEPTH ? ONI_PIXEL_FORMAT_DEPTH_1_MM : ONI_PIXEL_FORMAT_RGB888;
    mode_.resolutionX = kWidth;
    mode_.resolutionY = kHeight;
    mode_.fps = kFps;
  }
  ~SynthStream() override { stop(); }

  OniStatus start() override {
    running_ = true;
    thread_ = std::thread([this] { run(); });
    return ONI_STATUS_OK;
  }
  void stop() override {
    running_ = false;
    if (thread_.joinable()) thread_.join();
  }

  OniStatus getProperty(int id, void* data, int* size) override {
    switch (id) {
      case ONI_STREAM_PROPERTY_VIDEO_MODE:
        if (*size != sizeof(OniVideoMode)) return ONI_STATUS_BAD_PARAMETER;
        *static_cast<OniVideoMode*>(data) = mode_;
        return ONI_STATUS_OK;
      case ONI_STREAM_PROPERTY_MIRRORING:
        if (*size != sizeof(OniBool)) return ONI_STATUS_BAD_PARAMETER;
        *static_cast<OniBool*>(data) = mirroring_;
        return ONI_STATUS_OK;
      case ONI_STREAM_PROPERTY_HORIZONTAL_FOV:
      case ONI_STREAM_PROPERTY_VERTICAL_FOV:
        if (*size != sizeof(float)) return ONI_STATUS_BAD_PARAMETER;
        *static_cast<float*>(data) = id == ONI_STREAM_PROPERTY_HORIZONTAL_FOV ? 1.0225f : 0.7959f;  // ~58.6 x 45.6 deg
        return ONI_STATUS_OK;
      case ONI_STREAM_PROPERTY_MAX_VALUE:
      case ONI_STREAM_PROPERTY_MIN_VALUE:
        if (*size != sizeof(int)) return ONI_STATUS_BAD_PARAMETER;
        *static_cast<int*>(data) = id == ONI_STREAM_PROPERTY_MAX_VALUE ? 10000 : 0;
        return ONI_STATUS_OK;
      default:
        return ONI_STATUS_NOT_SUPPORTED;
    }
  }
  OniStatus setProperty(int id, const void* data, int size) override {
    if (id == ONI_STREAM_PROPERTY_VIDEO_MODE && size == sizeof(OniVideoMode)) {
      const OniVideoMode& m = *static_cast<const OniVideoMode*>(data);
      if (m.resolutionX != kWidth || m.resolutionY != kHeight || m.pixelFormat != mode_.pixelFormat)
        return ONI_STATUS_NOT_SUPPORTED;
      mode_ = m;
      return ONI_STATUS_OK;
    }
    if (id == ONI_STREAM_PROPERTY_MIRRORING && size == sizeof(OniBool)) {
      mirroring_ = *static_cast<const OniBool*>(data);
      if (type_ == ONI_SENSOR_DEPTH) g_state.depth_mirroring = mirroring_;
      return ONI_STATUS_OK;
    }
    return ONI_STATUS_NOT_SUPPORTED;
  }
  OniBool isPropertySupported(int id) override {
    return id == ONI_STREAM_PROPERTY_VIDEO_MODE || id == ONI_STREAM_PROPERTY_MIRRORING ||
           id == ONI_STREAM_PROPERTY_HORIZONTAL_FOV || id == ONI_STREAM_PROPERTY_VERTICAL_FOV ||
           id == ONI_STREAM_PROPERTY_MAX_VALUE || id == ONI_STREAM_PROPERTY_MIN_VALUE;
  }

 private:
  void run() {
    int index = 0;
    const auto start = std::chrono::steady_clock::now();
    while (running_) {
      std::this_thread::sleep_for(std::chrono::milliseconds(1000 / kFps));
      if (!g_state.connected || g_state.paused) continue;
      OniFrame* f = getServices().acquireFrame();
      if (!f) continue;
      f->sensorType = type_;
      f->videoMode = mode_;
      f->width = kWidth;
      f->height = kHeight;
      f->croppingEnabled = FALSE;
      f->cropOriginX = f->cropOriginY = 0;
      f->frameIndex = index++;
      // Both sensors stamp on one clock, so depth and colour of a tick pair up.
      f->timestamp = uint64_t(std::chrono::duration_cast<std::chrono::microseconds>(
                                  std::chrono::steady_clock::now() - start).count());
      if (type_ == ONI_SENSOR_DEPTH) {
        f->stride = kWidth * 2;
        f->dataSize = kWidth * kHeight * 2;
        auto* d = static_cast<uint16_t*>(f->data);
        for (int i = 0; i < kWidth * kHeight; ++i) d[i] = kDepthMm;
      } else {
        f->stride = kWidth * 3;
        f->dataSize = kWidth * kHeight * 3;
        auto* c = static_cast<OniRGB888Pixel*>(f->data);
        for (int i = 0; i < kWidth * kHeight; ++i) c[i] = kColour;
      }
      raiseNewFrame(f);
      getServices().releaseFrame(f);
    }
  }

  OniSensorType type_;
  OniVideoMode mode_{};
  OniBool mirroring_ = TRUE;  // like many devices: on until the application turns it off
  std::atomic<bool> running_{false};
  std::thread thread_;
};

class SynthDevice : public oni::driver::DeviceBase {
 public:
  SynthDevice() {
    for (int i = 0; i < 2; ++i) {
      modes_[i].pixelFormat = i == 0 ? ONI_PIXEL_FORMAT_DEPTH_1_MM : ONI_PIXEL_FORMAT_RGB888;
      modes_[i].resolutionX = kWidth;
      modes_[i].resolutionY = kHeight;
      modes_[i].fps = kFps;
      sensors_[i].sensorType = i == 0 ? ONI_SENSOR_DEPTH : ONI_SENSOR_COLOR;
      sensors_[i].numSupportedVideoModes = 1;
      sensors_[i].pSupportedVideoModes = &modes_[i];
    }
  }
  OniStatus getSensorInfoList(OniSensorInfo** infos, int* count) override {
    *infos = sensors_;
    *count = 2;
    return ONI_STATUS_OK;
  }
  oni::driver::StreamBase* createStream(OniSensorType type) override {
    if (type != ONI_SENSOR_DEPTH && type != ONI_SENSOR_COLOR) return nullptr;
    return new SynthStream(type);
  }
  void destroyStream(oni::driver::StreamBase* s) override { delete s; }
  OniBool isImageRegistrationModeSupported(OniImageRegistrationMode mode) override {
    return mode == ONI_IMAGE_REGISTRATION_OFF || mode == ONI_IMAGE_REGISTRATION_DEPTH_TO_COLOR;
  }
  OniStatus setProperty(int id, const void* data, int size) override {
    if (id == ONI_DEVICE_PROPERTY_IMAGE_REGISTRATION && size == sizeof(OniImageRegistrationMode)) {
      g_state.registration = *static_cast<const OniImageRegistrationMode*>(data);
      return ONI_STATUS_OK;
    }
    return ONI_STATUS_NOT_SUPPORTED;
  }
  OniStatus getProperty(int id, void* data, int* size) override {
    if (id == ONI_DEVICE_PROPERTY_IMAGE_REGISTRATION && *size == sizeof(OniImageRegistrationMode)) {
      *static_cast<OniImageRegistrationMode*>(data) = OniImageRegistrationMode(g_state.registration.load());
      return ONI_STATUS_OK;
    }
    return ONI_STATUS_NOT_SUPPORTED;
  }
  OniBool isPropertySupported(int id) override { return id == ONI_DEVICE_PROPERTY_IMAGE_REGISTRATION; }

 private:
  OniVideoMode modes_[2];
  OniSensorInfo sensors_[2];
};

class SynthDriver;
SynthDriver* g_driver = nullptr;

class SynthDriver : public oni::driver::DriverBase {
 public:
  explicit SynthDriver(OniDriverServices* services) : DriverBase(services) {
    std::memset(&info_, 0, sizeof info_);
    std::strcpy(info_.uri, "synth://0");
    std::strcpy(info_.vendor, "embodied-perceptron tests");
    std::strcpy(info_.name, "Synthetic RGB-D");
    g_driver = this;
  }
  ~SynthDriver() override { g_driver = nullptr; }
  OniStatus initialize(oni::driver::DeviceConnectedCallback connected, oni::driver::DeviceDisconnectedCallback disconnected,
                       oni::driver::DeviceStateChangedCallback changed, void* cookie) override {
    DriverBase::initialize(connected, disconnected, changed, cookie);
    deviceConnected(&info_);
    return ONI_STATUS_OK;
  }
  oni::driver::DeviceBase* deviceOpen(const char* uri, const char*) override {
    if (!g_state.connected || std::strcmp(uri, info_.uri) != 0) return nullptr;
    ++g_state.opens;
    return new SynthDevice();
  }
  void deviceClose(oni::driver::DeviceBase* d) override { delete d; }
  OniStatus tryDevice(const char* uri) override {
    return std::strcmp(uri, info_.uri) == 0 && g_state.connected ? ONI_STATUS_OK : ONI_STATUS_ERROR;
  }
  void shutdown() override {}

  void set_connected(bool on) {
    if (on == g_state.connected.load()) return;
    g_state.connected = on;
    if (on) deviceConnected(&info_);
    else deviceDisconnected(&info_);
  }

 private:
  OniDeviceInfo info_;
};

}  // namespace

ONI_EXPORT_DRIVER(SynthDriver)

// Test control: "disconnect", "connect", "pause" 0/1; queries "opens", "registration",
// "depth_mirroring". Returns -1 for an unknown key.
extern "C" ONI_C_API_EXPORT int ep_synth_oni_control(const char* key, int value) {
  if (!std::strcmp(key, "disconnect") || !std::strcmp(key, "connect")) {
    if (!g_driver) return -1;
    g_driver->set_connected(!std::strcmp(key, "connect"));
    return 0;
  }
  if (!std::strcmp(key, "pause")) {
    g_state.paused = value != 0;
    return 0;
  }
  if (!std::strcmp(key, "opens")) return g_state.opens;
  if (!std::strcmp(key, "registration")) return g_state.registration;
  if (!std::strcmp(key, "depth_mirroring")) return g_state.depth_mirroring;
  return -1;
}
