#include "npy_rows.h"

#include <gtest/gtest.h>

#include <cstring>

namespace ep::test {

NpyF32 load_f32(const std::string& path) {
  NpyF32 out;
  auto a = io::read_npy(path);
  EXPECT_TRUE(a.has_value()) << a.status().message();
  if (!a) return out;
  EXPECT_EQ(a->header.type, io::NpyType::kFloat32) << path;
  out.shape = a->header.shape;
  out.data.resize(a->header.element_count());
  std::memcpy(out.data.data(), a->data.data(), out.data.size() * 4);
  return out;
}

std::vector<int32_t> load_i32(const std::string& path, std::vector<uint64_t>* shape) {
  auto a = io::read_npy(path);
  EXPECT_TRUE(a.has_value()) << a.status().message();
  if (!a) return {};
  EXPECT_EQ(a->header.type, io::NpyType::kInt32) << path;
  if (shape) *shape = a->header.shape;
  std::vector<int32_t> v(a->header.element_count());
  std::memcpy(v.data(), a->data.data(), v.size() * 4);
  return v;
}

std::vector<uint8_t> load_u8(const std::string& path) {
  auto a = io::read_npy(path);
  EXPECT_TRUE(a.has_value()) << a.status().message();
  if (!a) return {};
  return a->data;
}

std::vector<float> pad_rows(const std::vector<float>& rows, size_t n, uint32_t c, size_t capacity) {
  const uint32_t c4 = (c + 3) / 4;
  std::vector<float> out(capacity * c4 * 4, 0.f);
  for (size_t r = 0; r < n; ++r) std::memcpy(&out[r * c4 * 4], &rows[r * c], c * 4);
  return out;
}

std::vector<float> unpad_rows(const std::vector<float>& rows, size_t n, uint32_t c) {
  const uint32_t c4 = (c + 3) / 4;
  std::vector<float> out(n * c);
  for (size_t r = 0; r < n; ++r) std::memcpy(&out[r * c], &rows[r * c4 * 4], c * 4);
  return out;
}

std::vector<int32_t> coords4(const std::vector<int32_t>& xyz, size_t n, size_t capacity) {
  std::vector<int32_t> out(capacity * 4, 0);
  for (size_t r = 0; r < n; ++r)
    for (int a = 0; a < 3; ++a) out[r * 4 + a] = xyz[r * 3 + a];
  return out;
}

std::vector<int32_t> coords3(const std::vector<int32_t>& xyzw, size_t n) {
  std::vector<int32_t> out(n * 3);
  for (size_t r = 0; r < n; ++r)
    for (int a = 0; a < 3; ++a) out[r * 3 + a] = xyzw[r * 4 + a];
  return out;
}

}  // namespace ep::test
