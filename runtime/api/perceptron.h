// The embeddable library's public face: continuous 3D detection inside a robot's own process.
//
//   embodied::Options opt;                       // capacities: 0 = the model's / the defaults
//   opt.capacities.image_width = 640; opt.capacities.image_height = 480;
//   auto p = embodied::Perceptron::open("detection.epm", opt);
//   if (!p) { std::puts(p.status().message()); return 1; }
//   embodied::Frame f;  ...                      // RGB, depth, intrinsics, camera-to-world, time
//   if (embodied::Status s = (*p)->push(f); !s) { ... }   // refused: nothing changed, counted
//   const embodied::Answer& a = (*p)->answer();  // 9-DoF boxes, labels, scores, counters
//
// Everything (device memory, host buffers, pipelines) is made in open() from the capacities;
// push() makes no heap and no Vulkan allocation. Errors are values (embodied/core/status.h);
// no exception leaves the library. One thread at a time per Perceptron.
//
// This header and embodied/core/status.h are the whole interface: they include nothing else of
// the project, and build as C++17.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>

#include "embodied/core/status.h"

namespace embodied {

using Status = ep::Status;
using StatusCode = ep::StatusCode;
template <typename T>
using Expected = ep::Expected<T>;

// What open() plans for. A 0 takes the model's value (views, points per frame) or the default
// named; beyond a capacity a frame is refused (images) or the excess dropped and counted.
struct Capacities {
  uint32_t views = 0;             // views kept for fusion (the model's mode.continuous.n_views)
  uint32_t points_per_frame = 0;  // points one view adds (the model's points.per_view)
  uint32_t voxels = 0;            // rows of the accumulated 1 cm voxel map (500000)
  uint32_t max_boxes = 0;         // boxes one answer keeps, the best (1000); the rest counted
  uint32_t image_width = 640, image_height = 480;  // largest colour image
  uint32_t depth_width = 0, depth_height = 0;      // largest depth image (0: the colour size)
};

struct Options {
  Capacities capacities;
  std::string device;       // a substring of the Vulkan device's name ("llvmpipe"); "" = the best
  bool validation = false;  // Vulkan validation layers, when installed
  // The rolling map's radius in metres around the camera; 0 = none (the oldest voxels still
  // go when the map could not take another frame).
  float map_radius = 0.f;
};

enum class PixelFormat : uint8_t { kRgb8, kBgr8 };

// Pinhole intrinsics in pixels of the image they belong to.
struct Intrinsics {
  double fx = 0, fy = 0, cx = 0, cy = 0;
};

// One RGB-D view. Pointers are read during push() only.
struct Frame {
  const uint8_t* colour = nullptr;  // 8-bit, 3 channels, `colour_stride` bytes per row
  PixelFormat format = PixelFormat::kRgb8;
  uint32_t width = 0, height = 0;
  size_t colour_stride = 0;  // 0: width * 3
  Intrinsics colour_intrinsics;
  const uint16_t* depth = nullptr;  // rows of depth_width values; 0 (or invalid_depth) = none
  uint32_t depth_width = 0, depth_height = 0;
  Intrinsics depth_intrinsics;      // fx == 0: the colour's, scaled to the depth size (registered)
  double depth_units_per_metre = 1000;
  uint16_t invalid_depth = 0;       // a raw value meaning "no measurement" besides 0
  // Camera -> world, 4x4 row-major; camera axes as OpenCV's (x right, y down, z forward), the
  // world's z axis up (gravity-aligned). Must be rigid and finite.
  std::array<double, 16> camera_to_world{1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};
  double timestamp = 0;  // seconds; never going back
};

// A 9-DoF box in the world frame: centre, size, then ZXY Euler angles (alpha, beta, gamma).
struct Box {
  std::array<float, 9> box{};
  uint32_t label = 0;  // index into class_name()
  float score = 0;
};

// Cumulative since open().
struct Counters {
  uint64_t frames = 0;                // accepted
  uint64_t refused_frames = 0;
  uint64_t frames_without_depth = 0;  // accepted, no valid depth: the image is fused, no points
  uint64_t voxel_overflow = 0;        // points or voxels dropped because a capacity was full
  uint64_t voxels_evicted = 0;        // voxels the rolling map removed
};

struct Answer {
  int64_t frame = -1;  // which push (0, 1, ...) it answers; -1 before the first
  double timestamp = 0;
  const Box* boxes = nullptr;  // best first; valid until the next push()
  size_t box_count = 0;
  uint32_t dropped_boxes = 0;  // beyond max_boxes
  uint32_t points = 0;         // points fed to the network
  uint32_t voxels = 0;         // voxels in the map
  Counters counters;
};

// What the library holds, and what it created on the Vulkan device (constant after open()).
struct Footprint {
  uint64_t device_bytes = 0;
  uint64_t host_bytes = 0;
  uint64_t vulkan_objects = 0;      // objects created since open() began
  uint64_t vulkan_allocations = 0;  // device memory allocations
  uint64_t refused_creations = 0;   // creations asked for after open(): always 0 unless a bug
  // After the first accepted push (every pipeline compiled by then): the shader compiler's
  // clean code pages dropped from the resident set (lavapipe's libLLVM; 0 for other drivers).
  uint64_t compiler_code_released_bytes = 0;
};

class Perceptron {
 public:
  // Opens a detection model file (models/FORMAT.md) and plans everything for `options`.
  static Expected<std::unique_ptr<Perceptron>> open(const std::string& model_path, const Options& options = {});
  ~Perceptron();
  Perceptron(const Perceptron&) = delete;
  Perceptron& operator=(const Perceptron&) = delete;

  // Fuses the view and answers for the scene so far. The first accepted frame also hands the
  // start-up's freed heap and the shader compiler's code pages back to the system (they would
  // stay resident otherwise); it allocates nothing either. A bad frame (no image, an image larger
  // than planned, a pose that is not rigid, time going back) is refused with kInvalidArgument
  // and changes nothing but the refused counter; other codes are failures of the device.
  Status push(const Frame& frame);
  const Answer& answer() const;

  // The capacities open() planned (zeros resolved).
  const Capacities& capacities() const;
  size_t class_count() const;
  const char* class_name(uint32_t label) const;  // "" beyond class_count()
  const char* device_name() const;
  Footprint footprint() const;

  struct Impl;

 private:
  explicit Perceptron(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace embodied
