// NumPy .npy files (format 1.0-3.0), little-endian, C order: reading checks every header field
// (the files come from users); writing is used by --dump and the tests.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "embodied/core/status.h"

namespace ep::io {

enum class NpyType : uint8_t { kFloat32, kFloat64, kInt32, kInt64, kUint8, kUint16 };
size_t npy_type_size(NpyType t);

struct NpyHeader {
  NpyType type = NpyType::kFloat32;
  std::vector<uint64_t> shape;
  size_t data_offset = 0;  // bytes from the start of the file
  uint64_t element_count() const;
};

// Parses the header of an in-memory .npy; checks that the data fits in `bytes`.
Expected<NpyHeader> parse_npy_header(std::span<const uint8_t> bytes);

struct NpyArray {
  NpyHeader header;
  std::vector<uint8_t> data;  // raw little-endian elements
};
Expected<NpyArray> read_npy(const std::string& path);

// Reads an N x C float32 (or float64, converted) array; checks C when expected_cols > 0.
Expected<std::vector<float>> read_npy_matrix_f32(const std::string& path, size_t expected_cols, size_t* rows);

Status write_npy(const std::string& path, NpyType type, std::span<const uint64_t> shape, const void* data);

}  // namespace ep::io
