// The synthetic room: a procedurally defined indoor scene (floor, four walls, ceiling, a few
// pieces of furniture as yawed boxes) that the project ray casts itself, so a fresh machine
// has an RGB-D input with exact poses. Coordinates are the aligned world: z up, floor z = 0.
// The walk (walk_scene, walk_pose): K such rooms in a row along +x, each opening into the next
// through a doorway, walked through from the first to the last.
#pragma once

#include <Eigen/Core>

#include <array>
#include <cstdint>
#include <vector>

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
  std::vector<Box> boxes;  // furniture, and the walls between the rooms of a walk
};

// The one fixed scene (deterministic).
const RoomScene& default_room();

// K rooms of the default room's size in a row: room k spans x in [6k - 3, 6k + 3]; the wall
// between two rooms has a doorway 1.2 m wide and 2.1 m high at y = 0; each room has its own
// furniture (the default room's pieces, moved off the path and coloured per room).
RoomScene walk_scene(uint32_t rooms);
constexpr double kRoomLength = 6.0;

// Camera-to-world of frame i of n of the walk through `rooms` rooms: each room's share of the
// frames starts with a pause at its centre (the same pose, a robot that stops), then the
// camera walks to the next room's centre (from the last room: 2 m on towards its end wall),
// at about 1.4 m, its heading swinging left and right with the distance walked.
Eigen::Matrix4d walk_pose(uint64_t i, uint64_t n, uint32_t rooms);

// Camera-to-world (aligned, OpenCV camera axes) of frame i of n along the smooth path: an
// ellipse around the room centre, at about 1.4 m, looking at the middle of the room.
Eigen::Matrix4d camera_path_pose(uint64_t i, uint64_t n);

// Ray casts one view: z-depth in units of 1/depth_shift metres (0 where nothing is hit within
// 20 m) and shaded BGR colour, both width x height, row-major.
void render_view(const RoomScene& scene, const Eigen::Matrix4d& cam2world, double fx, double fy, double cx, double cy,
                 uint32_t width, uint32_t height, float depth_shift, uint8_t* bgr, uint16_t* depth);

}  // namespace ep::drivers::synthetic
