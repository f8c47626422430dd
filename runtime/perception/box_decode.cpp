#include "embodied/perception/box_decode.h"

#include <cmath>
#include <type_traits>

#include "embodied/perception/ordered_product.h"

namespace ep::perception {
namespace {

// Every step is a float32 operation in the order torch evaluates it; no double intermediates.
Vec3f cross(const Vec3f& a, const Vec3f& b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}

Vec3f normalized(const Vec3f& v) {
  const float norm = std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
  const float denominator = norm + kOrtho6dEpsilon;
  return {v[0] / denominator, v[1] / denominator, v[2] / denominator};
}

// Mat3f is nine contiguous row-major floats; seen as an Eigen matrix without a copy.
using Row3f = Eigen::Matrix<float, 3, 3, Eigen::RowMajor>;
static_assert(sizeof(Mat3f) == 9 * sizeof(float) && std::is_standard_layout_v<Mat3f>);
Eigen::Map<const Row3f> as_eigen(const Mat3f& m) { return Eigen::Map<const Row3f>(m[0].data()); }

// Summed in the fixed order of ordered_product.h.
Mat3f multiply(const Mat3f& a, const Mat3f& b) {
  Mat3f out;
  Eigen::Map<Row3f>(out[0].data()) = ordered_product(as_eigen(a), as_eigen(b));
  return out;
}

}  // namespace

float face_distance(float scale, float raw) {
  const float d = std::exp(scale * raw);
  return d < kMinFaceDistance ? kMinFaceDistance : d;  // NaN fails the test and stays NaN
}

Mat3f ortho6d_to_matrix(const Vec3f& x_raw, const Vec3f& y_raw) {
  const Vec3f y = normalized(y_raw);
  const Vec3f z = normalized(cross(x_raw, y));
  const Vec3f x = cross(y, z);
  Mat3f r{};
  for (int i = 0; i < 3; ++i) r[i] = {x[i], y[i], z[i]};
  return r;
}

Vec3f matrix_to_euler_zxy(const Mat3f& r) {
  return {std::atan2(-r[0][1], r[1][1]), std::asin(r[2][1]), std::atan2(-r[2][0], r[2][2])};
}

Mat3f euler_zxy_to_matrix(const Vec3f& e) {
  const float ca = std::cos(e[0]), sa = std::sin(e[0]);
  const float cb = std::cos(e[1]), sb = std::sin(e[1]);
  const float cg = std::cos(e[2]), sg = std::sin(e[2]);
  const Mat3f rz{{{ca, -sa, 0.0f}, {sa, ca, 0.0f}, {0.0f, 0.0f, 1.0f}}};
  const Mat3f rx{{{1.0f, 0.0f, 0.0f}, {0.0f, cb, -sb}, {0.0f, sb, cb}}};
  const Mat3f ry{{{cg, 0.0f, sg}, {0.0f, 1.0f, 0.0f}, {-sg, 0.0f, cg}}};
  return multiply(multiply(rz, rx), ry);
}

void decode_box(std::span<const float, 3> anchor, std::span<const float, kBboxPredDims> d,
                std::span<float, kBoxDims> box) {
  const Vec3f shift{(d[1] - d[0]) / 2.0f, (d[3] - d[2]) / 2.0f, (d[5] - d[4]) / 2.0f};
  const Mat3f r6 = ortho6d_to_matrix({d[6], d[7], d[8]}, {d[9], d[10], d[11]});
  const Vec3f euler = matrix_to_euler_zxy(r6);
  const Mat3f re = euler_zxy_to_matrix(euler);
  for (int i = 0; i < 3; ++i) {
    box[i] = anchor[i] + (shift[0] * re[i][0] + shift[1] * re[i][1] + shift[2] * re[i][2]);
  }
  box[3] = d[0] + d[1];
  box[4] = d[2] + d[3];
  box[5] = d[4] + d[5];
  box[6] = euler[0];
  box[7] = euler[1];
  box[8] = euler[2];
}

Status decode_boxes(std::span<const float> anchors, std::span<const float> bbox_preds,
                    std::span<float> boxes) {
  const size_t n = anchors.size() / 3;
  if (anchors.size() != n * 3 || bbox_preds.size() != n * kBboxPredDims ||
      boxes.size() != n * kBoxDims) {
    return Status::error(StatusCode::kInvalidArgument,
                         "decode_boxes: %zu anchor floats, %zu bbox_pred floats and %zu box "
                         "floats are not N x 3, N x 12 and N x 9",
                         anchors.size(), bbox_preds.size(), boxes.size());
  }
  for (size_t i = 0; i < n; ++i) {
    decode_box(std::span<const float, 3>(anchors.data() + i * 3, 3),
               std::span<const float, kBboxPredDims>(bbox_preds.data() + i * kBboxPredDims,
                                                     kBboxPredDims),
               std::span<float, kBoxDims>(boxes.data() + i * kBoxDims, kBoxDims));
  }
  return Status::ok();
}

}  // namespace ep::perception
