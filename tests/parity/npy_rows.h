// Loading the reference's .npy dumps into the runtime's row layouts (padded vec4 rows, ivec4
// coordinates) and back, for the parity tests.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "embodied/io/npy.h"
#include "embodied/ops/kernel_map.h"

namespace ep::test {

struct NpyF32 {
  std::vector<uint64_t> shape;
  std::vector<float> data;
};
NpyF32 load_f32(const std::string& path);            // float32 (fails the test otherwise)
std::vector<int32_t> load_i32(const std::string& path, std::vector<uint64_t>* shape = nullptr);
std::vector<uint8_t> load_u8(const std::string& path);

// [rows][c] -> [capacity][C4 * 4] zero padded; and back.
std::vector<float> pad_rows(const std::vector<float>& rows, size_t n, uint32_t c, size_t capacity);
std::vector<float> unpad_rows(const std::vector<float>& rows, size_t n, uint32_t c);
// [rows][3] int32 -> [capacity][4]
std::vector<int32_t> coords4(const std::vector<int32_t>& xyz, size_t n, size_t capacity);
std::vector<int32_t> coords3(const std::vector<int32_t>& xyzw, size_t n);

}  // namespace ep::test
