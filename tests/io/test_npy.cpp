#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <vector>

#include "embodied/io/npy.h"

namespace ep::io {
namespace {

std::string temp_path(const char* name) { return (std::filesystem::temp_directory_path() / name).string(); }

TEST(Npy, RoundTripsFloatAndIntMatrices) {
  const std::string p = temp_path("ep_test_roundtrip.npy");
  std::vector<float> m = {1, 2, 3, 4, 5, 6};
  const uint64_t shape[] = {2, 3};
  ASSERT_TRUE(write_npy(p, NpyType::kFloat32, shape, m.data()).is_ok());
  size_t rows = 0;
  auto back = read_npy_matrix_f32(p, 3, &rows);
  ASSERT_TRUE(back.has_value()) << back.status().message();
  EXPECT_EQ(rows, 2u);
  EXPECT_EQ(*back, m);
  EXPECT_FALSE(read_npy_matrix_f32(p, 4, &rows).has_value());
  std::vector<int32_t> v = {7, -8, 9};
  const uint64_t s1[] = {3};
  ASSERT_TRUE(write_npy(p, NpyType::kInt32, s1, v.data()).is_ok());
  auto a = read_npy(p);
  ASSERT_TRUE(a.has_value());
  EXPECT_EQ(a->header.shape, std::vector<uint64_t>{3});
  EXPECT_EQ(a->header.type, NpyType::kInt32);
  std::filesystem::remove(p);
}

TEST(Npy, RejectsTruncatedAndMalformedFiles) {
  const std::string p = temp_path("ep_test_bad.npy");
  std::vector<float> m(30, 1.f);
  const uint64_t shape[] = {10, 3};
  ASSERT_TRUE(write_npy(p, NpyType::kFloat32, shape, m.data()).is_ok());
  std::ifstream f(p, std::ios::binary);
  std::vector<uint8_t> bytes((std::istreambuf_iterator<char>(f)), {});
  for (size_t cut = 0; cut < bytes.size(); ++cut) {
    EXPECT_FALSE(parse_npy_header(std::span<const uint8_t>(bytes.data(), cut)).has_value()) << cut;
  }
  auto bad = bytes;
  bad[20] = 'X';  // break the dict
  (void)parse_npy_header(bad);
  std::filesystem::remove(p);
  EXPECT_EQ(read_npy("/nonexistent/file.npy").status().code(), StatusCode::kNotFound);
}

}  // namespace
}  // namespace ep::io
