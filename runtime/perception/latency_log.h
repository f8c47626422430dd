// Per-answer latency: named entries in milliseconds (host work timed on the host clock, then
// the timed stages of the device segments), in a fixed array so that no frame allocates.
#pragma once

#include <array>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <span>

#include "embodied/vk/graph.h"

namespace ep::perception {

struct StageTime {
  const char* name;
  double ms;
};

using LatencyClock = std::chrono::steady_clock;
inline double ms_since(LatencyClock::time_point t0) {
  return std::chrono::duration<double, std::milli>(LatencyClock::now() - t0).count();
}

class LatencyLog {
 public:
  static constexpr size_t kCapacity = 32;  // entries beyond it are left out
  void clear() { count_ = 0; }
  void add(const char* name, double ms) {
    if (count_ < entries_.size()) entries_[count_++] = {name, ms};
  }
  // The device stages of `segment` that ran (other segments' timings are older runs).
  void add_stage_timings(const vk::Graph& graph, uint32_t segment) {
    for (const vk::StageTiming& t : graph.timings()) {
      if (t.segment == segment && t.gpu_ms > 0) add(t.name.c_str(), t.gpu_ms);
    }
  }
  // Every timed device stage of the graph that ran (an answer made of several segments).
  void add_all_stage_timings(const vk::Graph& graph) {
    for (const vk::StageTiming& t : graph.timings()) {
      if (t.gpu_ms > 0) add(t.name.c_str(), t.gpu_ms);
    }
  }
  std::span<const StageTime> entries() const { return {entries_.data(), count_}; }

 private:
  std::array<StageTime, kCapacity> entries_{};
  size_t count_ = 0;
};

}  // namespace ep::perception
