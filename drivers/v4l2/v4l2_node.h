// One V4L2 capture node: capability and format negotiation, a fixed ring of mmap buffers,
// streaming, dequeue with poll timeouts, and reconnection with back-off after an unplug.
#pragma once

#include <linux/videodev2.h>

#include <array>
#include <chrono>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "embodied/core/status.h"
#include "embodied/drivers/v4l2/v4l2_io.h"

namespace ep::drivers::v4l2 {

struct NodeConfig {
  std::string path;
  uint32_t width = 640, height = 480;
  std::vector<uint32_t> formats;  // acceptable pixel formats, in order of preference
  uint32_t buffers = 4;           // mmap ring size requested
  double fps = 0;                 // 0: leave the device's rate
};

struct DequeuedBuffer {
  uint32_t index = 0;
  std::span<const uint8_t> data;  // bytesused of the mapped buffer
  double timestamp = 0;           // seconds, the driver's clock (normally CLOCK_MONOTONIC)
  uint32_t sequence = 0;
  bool error_flag = false;        // V4L2_BUF_FLAG_ERROR: the device says the frame is broken
};

class Node {
 public:
  static constexpr uint32_t kMaxBuffers = 16;
  // Back-off between reconnection attempts: doubles from kFirst up to kMax.
  static constexpr std::chrono::milliseconds kReconnectFirst{100};
  static constexpr std::chrono::milliseconds kReconnectMax{2000};

  Node(V4l2Io& io, NodeConfig config) : io_(io), config_(std::move(config)) {}
  ~Node() { close(); }
  Node(const Node&) = delete;
  Node& operator=(const Node&) = delete;

  // Opens, negotiates, maps the ring and starts streaming.
  Status open();
  void close();
  bool connected() const { return fd_ >= 0; }
  int fd() const { return fd_; }
  const v4l2_pix_format& format() const { return format_; }
  const std::string& path() const { return config_.path; }
  const char* card() const { return card_; }
  uint32_t buffer_count() const { return n_buffers_; }

  // While disconnected: tries to open again when the back-off allows; kUnavailable until then.
  Status ensure_connected(std::chrono::steady_clock::time_point now);

  // Non-blocking dequeue of one ready buffer: kTimeout (EAGAIN: none ready), kUnavailable
  // (unplugged; the node closes itself and starts reconnecting).
  Status try_dequeue(DequeuedBuffer* out);
  Status requeue(uint32_t index);
  // Marks the node unplugged after poll reported POLLERR / POLLHUP.
  void mark_unplugged(const char* why);
  uint32_t reconnect_attempts() const { return attempts_; }
  uint64_t unplugs() const { return unplugs_; }

 private:
  Status negotiate();
  Status map_buffers();
  void unmap_buffers();
  Status fail_io(const char* what, int err);

  V4l2Io& io_;
  NodeConfig config_;
  int fd_ = -1;
  char card_[32] = {};
  v4l2_pix_format format_{};
  struct Mapping {
    void* addr = nullptr;
    size_t length = 0;
  };
  std::array<Mapping, kMaxBuffers> maps_{};
  uint32_t n_buffers_ = 0;
  bool streaming_ = false;
  bool ever_opened_ = false;
  std::chrono::steady_clock::time_point next_attempt_{};
  std::chrono::milliseconds backoff_{kReconnectFirst};
  uint32_t attempts_ = 0;
  uint64_t unplugs_ = 0;
};

}  // namespace ep::drivers::v4l2
