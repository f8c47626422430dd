// A small analytic scene for the odometry op tests: a room corner (floor, two walls) and a box
// face, seen by a pinhole camera at a given pose, as z-depth in metres.
#pragma once

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

namespace ep::ops::scene {

// `camera_to_world` in OpenCV axes; `noise_m` Gaussian depth noise; every 23rd pixel a hole.
inline std::vector<float> corner_view(uint32_t w, uint32_t h, float f, const Eigen::Isometry3f& camera_to_world,
                                      uint32_t seed, float noise_m = 0.001f) {
  std::mt19937 rng(seed);
  std::normal_distribution<float> noise(0.f, noise_m);
  const Eigen::Vector4f planes[] = {{0, -1, 0, 1.2f}, {1, 0, 0, 1.5f}, {0, 0, -1, 3.0f}, {0, 0, -1, 1.6f}};
  std::vector<float> d(size_t(w) * h, 0.f);
  for (uint32_t v = 0; v < h; ++v) {
    for (uint32_t u = 0; u < w; ++u) {
      const Eigen::Vector3f ray((u - (w - 1) / 2.f) / f, (v - (h - 1) / 2.f) / f, 1.f);
      const Eigen::Vector3f o = camera_to_world.translation(), dir = camera_to_world.linear() * ray;
      float best = 1e9f;
      for (int k = 0; k < 4; ++k) {
        const float den = planes[k].head<3>().dot(dir);
        if (std::abs(den) < 1e-6f) continue;
        const float t = -(planes[k].head<3>().dot(o) + planes[k].w()) / den;
        if (t <= 0) continue;
        const Eigen::Vector3f p = o + t * dir;
        if (k == 3 && !(p.x() > -0.3f && p.x() < 0.4f && p.y() > -0.2f && p.y() < 0.6f)) continue;  // the box face
        best = std::min(best, t);
      }
      // t along a ray with z = 1 is the z-depth.
      d[size_t(v) * w + u] = best < 8.f && (u * 7 + v * 13) % 23 ? best + (noise_m > 0 ? noise(rng) : 0.f) : 0.f;
    }
  }
  return d;
}

}  // namespace ep::ops::scene
