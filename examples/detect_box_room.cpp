// A minimal consumer of the embeddable library: opens a detection model, pushes three RGB-D
// frames of a box-shaped room (rendered here, with known camera poses) and prints each answer.
//
//   detect_box_room MODEL.epm [VULKAN_DEVICE]
//
// The demo model of the embodied-perceptron package
// (/usr/share/embodied-perceptron/models/demo-detection.epm) is random: its boxes show that the
// loop works, not what is in the room.
#include <embodied/api/perceptron.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

namespace {

constexpr uint32_t kWidth = 160, kHeight = 120;

// A 6 x 5 x 3 m room with a 1 m cube on its floor, in a world with z up.
struct Scene {
  float lo[3] = {0, 0, 0}, hi[3] = {6, 5, 3};
  float cube_lo[3] = {3.5f, 2.f, 0}, cube_hi[3] = {4.5f, 3.f, 1.f};
};

// Distance along `d` from `o` to where the ray leaves the room (`inside`) or enters the cube;
// `axis` gets the axis of the face hit. Returns < 0 when the cube is missed.
float ray_box(const float o[3], const float d[3], const float lo[3], const float hi[3], bool inside, int* axis) {
  float t_near = -1e30f, t_far = 1e30f;
  int near_axis = 0, far_axis = 0;
  for (int i = 0; i < 3; ++i) {
    if (std::fabs(d[i]) < 1e-9f) {
      if (o[i] < lo[i] || o[i] > hi[i]) return -1;
      continue;
    }
    float t0 = (lo[i] - o[i]) / d[i], t1 = (hi[i] - o[i]) / d[i];
    if (t0 > t1) std::swap(t0, t1);
    if (t0 > t_near) t_near = t0, near_axis = i;
    if (t1 < t_far) t_far = t1, far_axis = i;
  }
  if (t_near > t_far) return -1;
  *axis = inside ? far_axis : near_axis;
  return inside ? t_far : (t_near > 0 ? t_near : -1);
}

// Renders the view of a camera at `eye` looking horizontally along `yaw` (radians from +x):
// depth in millimetres, colour by the face hit with a 0.5 m checker. Fills the pose too.
void render(const Scene& s, const float eye[3], float yaw, const embodied::Intrinsics& k, std::vector<uint8_t>& rgb,
            std::vector<uint16_t>& depth, std::array<double, 16>& pose) {
  const float f[3] = {std::cos(yaw), std::sin(yaw), 0};  // camera z (forward)
  const float r[3] = {std::sin(yaw), -std::cos(yaw), 0};  // camera x (right)
  const float dn[3] = {0, 0, -1};                          // camera y (down)
  pose = {r[0], dn[0], f[0], eye[0], r[1], dn[1], f[1], eye[1], r[2], dn[2], f[2], eye[2], 0, 0, 0, 1};
  static const uint8_t kColours[4][3] = {{200, 80, 60}, {70, 160, 90}, {90, 110, 210}, {220, 200, 90}};
  for (uint32_t v = 0; v < kHeight; ++v) {
    for (uint32_t u = 0; u < kWidth; ++u) {
      const float x = float((u - k.cx) / k.fx), y = float((v - k.cy) / k.fy);  // camera ray, z = 1
      float d[3];
      for (int i = 0; i < 3; ++i) d[i] = r[i] * x + dn[i] * y + f[i];
      int axis = 0, cube_axis = 0;
      float t = ray_box(eye, d, s.lo, s.hi, true, &axis);
      const float tc = ray_box(eye, d, s.cube_lo, s.cube_hi, false, &cube_axis);
      const bool cube = tc > 0 && tc < t;
      if (cube) t = tc, axis = cube_axis;
      float p[3];
      for (int i = 0; i < 3; ++i) p[i] = eye[i] + t * d[i];
      const int checker = (int(std::floor(p[0] * 2)) + int(std::floor(p[1] * 2)) + int(std::floor(p[2] * 2))) & 1;
      const uint8_t* c = kColours[cube ? 3 : axis];
      for (int i = 0; i < 3; ++i) rgb[(size_t(v) * kWidth + u) * 3 + i] = uint8_t(c[i] * (checker ? 1.0f : 0.7f));
      depth[size_t(v) * kWidth + u] = uint16_t(std::lround(t * 1000.f));  // t is the z-depth: ray has z = 1
    }
  }
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: %s MODEL.epm [VULKAN_DEVICE]\n", argv[0]);
    return 2;
  }
  embodied::Options options;
  options.capacities.image_width = kWidth;
  options.capacities.image_height = kHeight;
  options.capacities.points_per_frame = 2000;
  options.capacities.voxels = 60000;
  options.capacities.views = 8;
  if (argc > 2) options.device = argv[2];
  auto opened = embodied::Perceptron::open(argv[1], options);
  if (!opened) {
    std::fprintf(stderr, "%s: %s\n", argv[0], opened.status().message());
    return 1;
  }
  embodied::Perceptron& perceptron = **opened;
  const embodied::Footprint fp = perceptron.footprint();
  std::printf("opened %s on %s: %zu classes, %.1f MiB on the device\n", argv[1], perceptron.device_name(),
              perceptron.class_count(), double(fp.device_bytes) / (1 << 20));

  const Scene scene;
  const embodied::Intrinsics k{120, 120, kWidth / 2.0, kHeight / 2.0};
  std::vector<uint8_t> rgb(size_t(kWidth) * kHeight * 3);
  std::vector<uint16_t> depth(size_t(kWidth) * kHeight);
  embodied::Frame frame;
  frame.colour = rgb.data();
  frame.format = embodied::PixelFormat::kRgb8;
  frame.width = frame.depth_width = kWidth;
  frame.height = frame.depth_height = kHeight;
  frame.colour_intrinsics = k;
  frame.depth = depth.data();
  frame.depth_units_per_metre = 1000;
  for (int i = 0; i < 3; ++i) {
    const float eye[3] = {1.5f, 1.5f + 0.5f * i, 1.4f};
    render(scene, eye, 0.3f + 0.25f * i, k, rgb, depth, frame.camera_to_world);
    frame.timestamp = 0.1 * i;
    if (embodied::Status s = perceptron.push(frame); !s) {
      std::fprintf(stderr, "%s: frame %d: %s\n", argv[0], i, s.message());
      return 1;
    }
    const embodied::Answer& a = perceptron.answer();
    std::printf("answer %lld: %zu boxes, %u points, %u voxels", (long long)a.frame, a.box_count, a.points, a.voxels);
    if (a.box_count) {
      const embodied::Box& b = a.boxes[0];
      std::printf("; best %s %.2f at (%.2f, %.2f, %.2f) size (%.2f, %.2f, %.2f)", perceptron.class_name(b.label),
                  b.score, b.box[0], b.box[1], b.box[2], b.box[3], b.box[4], b.box[5]);
    }
    std::printf("\n");
  }
  const embodied::Counters& c = perceptron.answer().counters;
  std::printf("%llu frames, %llu refused, %llu without depth\n", (unsigned long long)c.frames,
              (unsigned long long)c.refused_frames, (unsigned long long)c.frames_without_depth);
  return 0;
}
