#include "tools/embodied/box_outputs.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>

#include <opencv2/imgproc.hpp>

#include "embodied/io/image_codec.h"
#include "embodied/core/alloc_stats.h"
#include "embodied/perception/view_geometry.h"

namespace ep::cli {
namespace {

// The 12 edges between box_corners() indices.
constexpr int kEdges[12][2] = {{0, 1}, {1, 2}, {2, 3}, {3, 0}, {4, 5}, {5, 6}, {6, 7}, {7, 4}, {0, 4}, {1, 5}, {2, 6}, {3, 7}};

cv::Scalar class_colour(uint32_t label) {
  const uint32_t h = label * 2654435761u;
  return cv::Scalar(64 + (h & 127), 64 + ((h >> 8) & 127), 64 + ((h >> 16) & 127));
}

constexpr int kMapSize = 640;  // pixels of the top-down picture, square

std::string name_for(int64_t frame, const char* ext) {
  char buf[40];
  std::snprintf(buf, sizeof(buf), "/frame_%06lld.%s", static_cast<long long>(frame), ext);
  return buf;
}

}  // namespace

std::array<std::array<double, 3>, 8> box_corners(const std::array<float, 9>& b) {
  const double ca = std::cos(b[6]), sa = std::sin(b[6]), cb = std::cos(b[7]), sb = std::sin(b[7]);
  const double cg = std::cos(b[8]), sg = std::sin(b[8]);
  // R = Rz(alpha) Rx(beta) Ry(gamma)
  const double R[3][3] = {{ca * cg - sa * sb * sg, -sa * cb, ca * sg + sa * sb * cg},
                          {sa * cg + ca * sb * sg, ca * cb, sa * sg - ca * sb * cg},
                          {-cb * sg, sb, cb * cg}};
  constexpr int kBits[8][3] = {{0, 0, 0}, {0, 0, 1}, {0, 1, 1}, {0, 1, 0}, {1, 0, 0}, {1, 0, 1}, {1, 1, 1}, {1, 1, 0}};
  std::array<std::array<double, 3>, 8> out;
  for (int i = 0; i < 8; ++i) {
    const double l[3] = {b[3] * (kBits[i][0] - 0.5), b[4] * (kBits[i][1] - 0.5), b[5] * (kBits[i][2] - 0.5)};
    for (int a = 0; a < 3; ++a) out[i][a] = b[a] + R[a][0] * l[0] + R[a][1] * l[1] + R[a][2] * l[2];
  }
  return out;
}

Status BoxOutputs::open(const std::string& overlay_dir, const std::string& top_down_dir, const std::string& ply_dir,
                        uint32_t max_width, uint32_t max_height, uint32_t max_points, uint32_t max_boxes) {
  overlay_dir_ = overlay_dir;
  top_down_dir_ = top_down_dir;
  ply_dir_ = ply_dir;
  std::error_code ec;
  for (const std::string& d : {overlay_dir, top_down_dir, ply_dir}) {
    if (d.empty()) continue;
    std::filesystem::create_directories(d, ec);
    if (ec) return Status::error(StatusCode::kIoError, "cannot create '%s'", d.c_str());
  }
  if (!overlay_dir.empty()) canvas_.resize(size_t(max_width) * max_height * 3);
  if (!top_down_dir.empty()) map_.resize(size_t(kMapSize) * kMapSize * 3);
  if (wants_points()) {
    points_.resize(size_t(max_points) * 3);
    text_.resize(256);
  }
  (void)max_boxes;
  return Status::ok();
}

Status BoxOutputs::write(int64_t frame, const perception::FrameInput* f, const perception::DetectionResult& a,
                         const std::vector<std::string>& names, std::span<const float> points) {
  if (!overlay_dir_.empty() && f && f->bgr) {  // a depth-only frame has no picture to draw on
    std::memcpy(canvas_.data(), f->bgr, size_t(f->width) * f->height * 3);
    cv::Mat img(int(f->height), int(f->width), CV_8UC3, canvas_.data(), f->stride);
    auto proj = perception::projection_matrix(f->cam2img, f->axis_align, f->cam2global);
    if (!proj) return proj.status();
    const auto& P = *proj;
    alloc::ScopeGuard codec(alloc::Scope::kCodec);  // OpenCV drawing and PNG encoding allocate
    for (const perception::DetectionBox& b : a.boxes) {
      const auto c = box_corners(b.box);
      cv::Point pts[8];
      bool in_front = true;
      for (int i = 0; i < 8; ++i) {
        const double x = P[0] * c[i][0] + P[1] * c[i][1] + P[2] * c[i][2] + P[3];
        const double y = P[4] * c[i][0] + P[5] * c[i][1] + P[6] * c[i][2] + P[7];
        const double z = P[8] * c[i][0] + P[9] * c[i][1] + P[10] * c[i][2] + P[11];
        if (z <= 1e-3) in_front = false;
        pts[i] = cv::Point(int(std::lround(x / std::max(z, 1e-3))), int(std::lround(y / std::max(z, 1e-3))));
      }
      if (!in_front) continue;
      const cv::Scalar col = class_colour(b.label);
      for (const auto& e : kEdges) cv::line(img, pts[e[0]], pts[e[1]], col, 1, cv::LINE_AA);
      const std::string& label = b.label < names.size() ? names[b.label] : std::string("?");
      cv::putText(img, label, pts[6], cv::FONT_HERSHEY_SIMPLEX, 0.4, col, 1, cv::LINE_AA);
    }
    const std::string path = overlay_dir_ + name_for(frame, "png");
    EP_RETURN_IF_ERROR(io::write_png_bgr8(path, img.data, uint32_t(img.cols), uint32_t(img.rows), img.step));
  }
  if (!top_down_dir_.empty()) EP_RETURN_IF_ERROR(write_top_down(frame, a, names, points));
  if (!ply_dir_.empty()) {
    const std::string path = ply_dir_ + name_for(frame, "ply");
    std::FILE* out = std::fopen(path.c_str(), "w");
    if (!out) return Status::error(StatusCode::kIoError, "cannot write '%s'", path.c_str());
    const size_t np = points.size() / 3, nb = a.boxes.size();
    std::fprintf(out,
                 "ply\nformat ascii 1.0\ncomment embodied-perceptron: voxel points and detected boxes\n"
                 "element vertex %zu\nproperty float x\nproperty float y\nproperty float z\n"
                 "property uchar red\nproperty uchar green\nproperty uchar blue\n"
                 "element edge %zu\nproperty int vertex1\nproperty int vertex2\nend_header\n",
                 np + 8 * nb, 12 * nb);
    for (size_t i = 0; i < np; ++i) std::fprintf(out, "%.4f %.4f %.4f 180 180 180\n", points[i * 3], points[i * 3 + 1], points[i * 3 + 2]);
    for (const perception::DetectionBox& b : a.boxes) {
      const cv::Scalar col = class_colour(b.label);
      for (const auto& c : box_corners(b.box)) {
        std::fprintf(out, "%.4f %.4f %.4f %d %d %d\n", c[0], c[1], c[2], int(col[2]), int(col[1]), int(col[0]));
      }
    }
    for (size_t k = 0; k < nb; ++k)
      for (const auto& e : kEdges) std::fprintf(out, "%zu %zu\n", np + 8 * k + e[0], np + 8 * k + e[1]);
    if (std::fclose(out) != 0) return Status::error(StatusCode::kIoError, "short write to '%s'", path.c_str());
  }
  return Status::ok();
}

// The map from above (+z up, +x right, +y up in the picture): the voxel points in grey, darker
// where higher, the boxes' footprints (their bottom faces) in their class's colour with the label,
// the scale in the corner. The view fits the points and boxes of this answer.
Status BoxOutputs::write_top_down(int64_t frame, const perception::DetectionResult& a,
                                  const std::vector<std::string>& names, std::span<const float> points) {
  const size_t np = points.size() / 3;
  double lo[2] = {1e30, 1e30}, hi[2] = {-1e30, -1e30}, zlo = 1e30, zhi = -1e30;
  for (size_t i = 0; i < np; ++i) {
    for (int k = 0; k < 2; ++k) lo[k] = std::min(lo[k], double(points[i * 3 + k])), hi[k] = std::max(hi[k], double(points[i * 3 + k]));
    zlo = std::min(zlo, double(points[i * 3 + 2])), zhi = std::max(zhi, double(points[i * 3 + 2]));
  }
  for (const perception::DetectionBox& b : a.boxes) {
    for (const auto& c : box_corners(b.box)) {
      for (int k = 0; k < 2; ++k) lo[k] = std::min(lo[k], c[k]), hi[k] = std::max(hi[k], c[k]);
    }
  }
  if (lo[0] > hi[0]) lo[0] = lo[1] = -1, hi[0] = hi[1] = 1;  // nothing yet: an empty 2 m square
  const double margin = 24, span = std::max({hi[0] - lo[0], hi[1] - lo[1], 0.5});
  const double scale = (kMapSize - 2 * margin) / span;  // pixels per metre
  const double cx = 0.5 * (lo[0] + hi[0]), cy = 0.5 * (lo[1] + hi[1]);
  auto px = [&](double x, double y) {
    return cv::Point(int(std::lround(kMapSize / 2.0 + (x - cx) * scale)), int(std::lround(kMapSize / 2.0 - (y - cy) * scale)));
  };
  std::memset(map_.data(), 255, map_.size());
  cv::Mat img(kMapSize, kMapSize, CV_8UC3, map_.data());
  const double zr = zhi > zlo ? zhi - zlo : 1.0;
  for (size_t i = 0; i < np; ++i) {
    const cv::Point p = px(points[i * 3], points[i * 3 + 1]);
    if (p.x < 0 || p.y < 0 || p.x >= kMapSize || p.y >= kMapSize) continue;
    const uint8_t g = uint8_t(200 - 140 * (points[i * 3 + 2] - zlo) / zr);
    uint8_t* q = map_.data() + (size_t(p.y) * kMapSize + p.x) * 3;
    if (q[0] > g) q[0] = q[1] = q[2] = g;
  }
  alloc::ScopeGuard codec(alloc::Scope::kCodec);  // OpenCV drawing and PNG encoding allocate
  for (const perception::DetectionBox& b : a.boxes) {
    const auto c = box_corners(b.box);
    // The bottom face: corners 0 (000), 3 (010), 7 (110), 4 (100).
    const cv::Point f[4] = {px(c[0][0], c[0][1]), px(c[3][0], c[3][1]), px(c[7][0], c[7][1]), px(c[4][0], c[4][1])};
    const cv::Scalar col = class_colour(b.label);
    for (int k = 0; k < 4; ++k) cv::line(img, f[k], f[(k + 1) % 4], col, 2, cv::LINE_AA);
    const std::string& label = b.label < names.size() ? names[b.label] : std::string("?");
    cv::putText(img, label, f[2], cv::FONT_HERSHEY_SIMPLEX, 0.4, col, 1, cv::LINE_AA);
  }
  const cv::Point bar0(16, kMapSize - 16), bar1(16 + int(std::lround(scale)), kMapSize - 16);
  cv::line(img, bar0, bar1, cv::Scalar(0, 0, 0), 2);
  cv::putText(img, "1 m", cv::Point(bar1.x + 6, bar1.y + 4), cv::FONT_HERSHEY_SIMPLEX, 0.4, cv::Scalar(0, 0, 0), 1,
              cv::LINE_AA);
  const std::string path = top_down_dir_ + name_for(frame, "png");
  return io::write_png_bgr8(path, img.data, uint32_t(kMapSize), uint32_t(kMapSize), img.step);
}

}  // namespace ep::cli
