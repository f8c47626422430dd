// Optional outputs of `embodied run`: overlay PNGs (the boxes projected into the colour image),
// top-down PNGs (the map from above: voxel points and box footprints) and PLY files (the voxel
// points and the boxes as wireframes), one per answer. Buffers are
// sized at start-up; image encoding runs in the codec allocation scope.
#pragma once

#include <array>
#include <string>
#include <vector>

#include "embodied/core/status.h"
#include "embodied/perception/detector.h"

namespace ep::cli {

// The 8 corners of a 9-DoF box (centre, size, ZXY Euler), in the order
// (000, 001, 011, 010, 100, 101, 111, 110) over (x, y, z) as the official code lists them.
std::array<std::array<double, 3>, 8> box_corners(const std::array<float, 9>& box);

class BoxOutputs {
 public:
  Status open(const std::string& overlay_dir, const std::string& top_down_dir, const std::string& ply_dir,
              uint32_t max_width, uint32_t max_height, uint32_t max_points, uint32_t max_boxes);
  bool enabled() const { return !overlay_dir_.empty() || !top_down_dir_.empty() || !ply_dir_.empty(); }
  bool wants_points() const { return !ply_dir_.empty() || !top_down_dir_.empty(); }
  // Overlay: `frame` is the colour image (BGR8) the answer's last view came from.
  Status write(int64_t frame, const perception::FrameInput* colour, const perception::DetectionResult& answer,
               const std::vector<std::string>& class_names, std::span<const float> points);
  std::span<float> point_buffer() { return points_; }

 private:
  Status write_top_down(int64_t frame, const perception::DetectionResult& a, const std::vector<std::string>& names,
                        std::span<const float> points);

  std::string overlay_dir_, top_down_dir_, ply_dir_;
  std::vector<uint8_t> canvas_;
  std::vector<uint8_t> map_;  // the top-down picture, kMapSize x kMapSize BGR
  std::vector<float> points_;
  std::vector<char> text_;
};

}  // namespace ep::cli
