#include "embodied/drivers/synthetic/room_scene.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>

namespace ep::drivers::synthetic {

const RoomScene& default_room() {
  static const RoomScene scene = [] {
    RoomScene s;
    s.boxes = {
        {{0.4f, 0.3f, 0.375f}, {1.2f, 0.8f, 0.75f}, 0.0f, {40, 90, 150}, "table"},
        {{-2.65f, 0.6f, 0.9f}, {0.6f, 1.5f, 1.8f}, 0.0f, {60, 60, 170}, "cabinet"},
        {{0.2f, -2.0f, 0.4f}, {2.0f, 0.9f, 0.8f}, 0.0f, {150, 80, 60}, "sofa"},
        {{1.9f, 1.6f, 0.25f}, {0.5f, 0.5f, 0.5f}, 0.52f, {50, 170, 200}, "box"},
        {{-0.6f, 1.1f, 0.45f}, {0.5f, 0.5f, 0.9f}, 0.26f, {70, 150, 70}, "chair"},
    };
    return s;
  }();
  return scene;
}

RoomScene walk_scene(uint32_t rooms) {
  RoomScene s;
  const float len = float(kRoomLength);
  s.room_max.x() = len * float(rooms) - 3.0f;
  // The pieces of the default room, moved off the path (|y| >= 0.6 m) so the walk goes by.
  const Box pieces[] = {
      {{0.6f, 1.5f, 0.375f}, {1.2f, 0.8f, 0.75f}, 0.0f, {40, 90, 150}, "table"},
      {{-2.6f, 1.4f, 0.9f}, {0.6f, 1.5f, 1.8f}, 0.0f, {60, 60, 170}, "cabinet"},
      {{1.0f, -1.9f, 0.4f}, {2.0f, 0.9f, 0.8f}, 0.0f, {150, 80, 60}, "sofa"},
      {{1.9f, -0.95f, 0.25f}, {0.5f, 0.5f, 0.5f}, 0.52f, {50, 170, 200}, "box"},
      {{-1.0f, -1.5f, 0.45f}, {0.5f, 0.5f, 0.9f}, 0.26f, {70, 150, 70}, "chair"},
  };
  for (uint32_t k = 0; k < rooms; ++k) {
    const float cx = len * float(k);
    for (size_t b = 0; b < std::size(pieces); ++b) {
      Box box = pieces[b];
      box.centre.x() += cx;
      const auto& col = pieces[(b + k) % std::size(pieces)].bgr;  // each room its own colours
      box.bgr = col;
      box.yaw += 0.2f * float(k % 3);
      s.boxes.push_back(box);
    }
    if (k + 1 == rooms) continue;
    // The wall to the next room, 0.1 m thick, around a doorway 1.2 m x 2.1 m at y = 0.
    const float x = cx + 0.5f * len;
    const std::array<uint8_t, 3> wall = {200, 210, 215};
    s.boxes.push_back({{x, -1.55f, 1.35f}, {0.1f, 1.9f, 2.7f}, 0.0f, wall, "wall"});
    s.boxes.push_back({{x, 1.55f, 1.35f}, {0.1f, 1.9f, 2.7f}, 0.0f, wall, "wall"});
    s.boxes.push_back({{x, 0.0f, 2.4f}, {0.1f, 1.2f, 0.6f}, 0.0f, wall, "wall"});
  }
  return s;
}

namespace {

// Camera-to-world from a centre and a point looked at (OpenCV axes, no roll).
Eigen::Matrix4d look_at(const Eigen::Vector3d& c, const Eigen::Vector3d& target) {
  const Eigen::Vector3d f = (target - c).normalized();
  const Eigen::Vector3d right = f.cross(Eigen::Vector3d::UnitZ()).normalized();
  const Eigen::Vector3d down = f.cross(right);
  Eigen::Matrix4d t = Eigen::Matrix4d::Identity();
  t.block<3, 1>(0, 0) = right;
  t.block<3, 1>(0, 1) = down;
  t.block<3, 1>(0, 2) = f;
  t.block<3, 1>(0, 3) = c;
  return t;
}

}  // namespace

Eigen::Matrix4d walk_pose(uint64_t i, uint64_t n, uint32_t rooms) {
  const uint32_t k_rooms = rooms ? rooms : 1;
  const double t = double(std::min(i, n ? n - 1 : 0)) / double(n ? n : 1) * k_rooms;  // rooms walked, 0..K
  const uint32_t k = std::min<uint32_t>(uint32_t(t), k_rooms - 1);
  const double u = t - double(k);
  constexpr double kPause = 0.15;
  const double w = u < kPause ? 0.0 : (u - kPause) / (1.0 - kPause);
  const double ease = w * w * (3.0 - 2.0 * w);
  const double leg = k + 1 < k_rooms ? kRoomLength : 2.0;
  const double x = kRoomLength * k + leg * ease;
  const double heading = 1.1 * std::sin(x * M_PI / 3.0);  // radians from +x, swings with the distance
  const Eigen::Vector3d c(x, 0.2 * std::sin(x * 1.3), 1.4);
  const Eigen::Vector3d target = c + Eigen::Vector3d(1.5 * std::cos(heading), 1.5 * std::sin(heading), -0.6);
  return look_at(c, target);
}

Eigen::Matrix4d camera_path_pose(uint64_t i, uint64_t n) {
  const double a = 2.0 * M_PI * double(i) / double(n ? n : 1);
  const Eigen::Vector3d c(1.6 * std::cos(a), 1.2 * std::sin(a), 1.4 + 0.1 * std::sin(2 * a));
  const Eigen::Vector3d target(0.3 * std::cos(a + 0.5), 0.2 * std::sin(a + 0.5), 0.7);
  return look_at(c, target);
}

namespace {

struct Hit {
  float t = std::numeric_limits<float>::infinity();
  Eigen::Vector3f normal;
  int surface = -1;  // 0 floor, 1 ceiling, 2 walls, 10 + box index
};

// Slab test of a ray against an axis-aligned box [lo, hi]; enter distance and the hit normal.
inline bool slab(const Eigen::Vector3f& o, const Eigen::Vector3f& inv_d, const Eigen::Vector3f& lo,
                 const Eigen::Vector3f& hi, float* t_enter, int* axis, float* sign) {
  float t0 = 0, t1 = std::numeric_limits<float>::infinity();
  int ax = -1;
  float sg = 0;
  for (int k = 0; k < 3; ++k) {
    float a = (lo[k] - o[k]) * inv_d[k];
    float b = (hi[k] - o[k]) * inv_d[k];
    float s = -1;
    if (a > b) {
      std::swap(a, b);
      s = 1;
    }
    if (a > t0) {
      t0 = a;
      ax = k;
      sg = s;
    }
    t1 = std::min(t1, b);
    if (t0 > t1) return false;
  }
  if (ax < 0) return false;  // ray starts inside the box
  *t_enter = t0;
  *axis = ax;
  *sign = sg;
  return true;
}

}  // namespace

void render_view(const RoomScene& scene, const Eigen::Matrix4d& cam2world, double fx, double fy, double cx, double cy,
                 uint32_t width, uint32_t height, float depth_shift, uint8_t* bgr, uint16_t* depth) {
  const Eigen::Matrix3f r = cam2world.topLeftCorner<3, 3>().cast<float>();
  const Eigen::Vector3f o = cam2world.topRightCorner<3, 1>().cast<float>();
  const Eigen::Vector3f light = Eigen::Vector3f(0.3f, -0.5f, 0.8f).normalized();
  // Boxes in their own frames: a ray is rotated by -yaw about the box centre.
  struct Local {
    Eigen::Matrix3f world_to_box;
    Eigen::Vector3f o, lo, hi;
  };
  const int boxes = static_cast<int>(scene.boxes.size());
  constexpr int kMaxBoxes = 128;
  Local locals[kMaxBoxes];
  for (int b = 0; b < std::min(boxes, kMaxBoxes); ++b) {
    const Box& box = scene.boxes[b];
    locals[b].world_to_box = Eigen::AngleAxisf(-box.yaw, Eigen::Vector3f::UnitZ()).toRotationMatrix();
    locals[b].o = locals[b].world_to_box * (o - box.centre);
    locals[b].hi = box.size * 0.5f;
    locals[b].lo = -locals[b].hi;
  }
  const float max_depth = std::min(20.0f, 65535.0f / depth_shift);
  for (uint32_t v = 0; v < height; ++v) {
    for (uint32_t u = 0; u < width; ++u) {
      const Eigen::Vector3f d_cam(float((u - cx) / fx), float((v - cy) / fy), 1.0f);  // z = 1: t is z-depth
      const Eigen::Vector3f d = r * d_cam;
      const Eigen::Vector3f inv_d = d.cwiseInverse();
      Hit hit;
      // Room from inside: the nearest exit plane.
      for (int k = 0; k < 3; ++k) {
        if (d[k] == 0) continue;
        const float plane = d[k] > 0 ? scene.room_max[k] : scene.room_min[k];
        const float t = (plane - o[k]) * inv_d[k];
        if (t > 0 && t < hit.t) {
          hit.t = t;
          hit.normal = Eigen::Vector3f::Zero();
          hit.normal[k] = d[k] > 0 ? -1.f : 1.f;
          hit.surface = k == 2 ? (d[k] > 0 ? 1 : 0) : 2;
        }
      }
      for (int b = 0; b < std::min(boxes, kMaxBoxes); ++b) {
        const Eigen::Vector3f db = locals[b].world_to_box * d;
        float t;
        int axis;
        float sign;
        if (slab(locals[b].o, db.cwiseInverse(), locals[b].lo, locals[b].hi, &t, &axis, &sign) && t < hit.t) {
          hit.t = t;
          Eigen::Vector3f n = Eigen::Vector3f::Zero();
          n[axis] = sign;
          hit.normal = locals[b].world_to_box.transpose() * n;
          hit.surface = 10 + b;
        }
      }
      const size_t px = size_t(v) * width + u;
      uint8_t* c = bgr + px * 3;
      if (hit.surface < 0 || hit.t > max_depth) {
        depth[px] = 0;
        c[0] = c[1] = c[2] = 0;
        continue;
      }
      depth[px] = uint16_t(std::lround(hit.t * depth_shift));
      const Eigen::Vector3f p = o + hit.t * d;
      float base[3];
      if (hit.surface == 0) {  // floor: 0.5 m tiles
        const bool odd = (int(std::floor(p.x() * 2)) + int(std::floor(p.y() * 2))) & 1;
        base[0] = odd ? 70.f : 110.f; base[1] = odd ? 110.f : 150.f; base[2] = odd ? 150.f : 190.f;
      } else if (hit.surface == 1) {
        base[0] = base[1] = base[2] = 235.f;
      } else if (hit.surface == 2) {  // walls: a faint vertical stripe every 0.4 m
        const float along = std::abs(hit.normal.x()) > 0.5f ? p.y() : p.x();
        const bool stripe = int(std::floor(along * 2.5f)) & 1;
        base[0] = stripe ? 200.f : 185.f; base[1] = stripe ? 215.f : 200.f; base[2] = stripe ? 220.f : 210.f;
      } else {
        const auto& col = scene.boxes[hit.surface - 10].bgr;
        base[0] = col[0]; base[1] = col[1]; base[2] = col[2];
      }
      const float shade = 0.55f + 0.45f * std::max(0.0f, hit.normal.dot(light));
      for (int k = 0; k < 3; ++k) c[k] = uint8_t(std::clamp(base[k] * shade, 0.0f, 255.0f));
    }
  }
}

}  // namespace ep::drivers::synthetic
