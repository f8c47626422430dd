// The synthetic room: a procedurally defined indoor scene (floor, four walls, ceiling, a few
// pieces of furniture as yawed boxes) that the project ray casts itself, so a fresh machine
// has an RGB-D input with exact poses. Coordinates are the aligned world: z up, floor z = 0.
#pragma once

#include <Eigen/Core>

#include <array>
#include <cstdint>

namespace ep::drivers::synthetic {

struct Box {
  Eigen::Vector3f centre;  // of the box, metres
  Eigen::Vector3f size;    // full extents along its own axes
  float yaw = 0;           // radians about +z
  std::array<uint8_t, 3> bgr;
  const char* label;
};

struct RoomScene {
  Eigen::Vector3f room_min{-3.0f, -2.5f, 0.0f};
  Eigen::Vector3f room_max{3.0f, 2.5f, 2.7f};
  static constexpr int kBoxes = 5;
  std::array<Box, kBoxes> boxes;
};

// The one fixed scene (deterministic).
const RoomScene& default_room();

// Camera-to-world (aligned, OpenCV camera axes) of frame i of n along the smooth path: an
// ellipse around the room centre, at about 1.4 m, looking at the middle of the room.
Eigen::Matrix4d camera_path_pose(uint64_t i, uint64_t n);

// Ray casts one view: z-depth in units of 1/depth_shift metres (0 where nothing is hit within
// 20 m) and shaded BGR colour, both width x height, row-major.
void render_view(const RoomScene& scene, const Eigen::Matrix4d& cam2world, double fx, double fy, double cx, double cy,
                 uint32_t width, uint32_t height, float depth_shift, uint8_t* bgr, uint16_t* depth);

}  // namespace ep::drivers::synthetic
