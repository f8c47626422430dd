// Writing a pipeline's intermediate tensors as .npy files (docs/dump-names.md): the folder,
// float32 / int32 arrays, and device rows back on the host. A debugging path: it allocates.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "embodied/core/status.h"
#include "embodied/vk/graph.h"

namespace ep::perception {

// Creates `dir` (and its parents) when missing.
Status make_dump_dir(const std::string& dir);
Status write_f32(const std::string& path, std::vector<uint64_t> shape, const std::vector<float>& v);
Status write_i32(const std::string& path, std::vector<uint64_t> shape, const std::vector<int32_t>& v);

// Rows as [rows][3] int32 coordinates or [rows][channels] floats from row `first_row` of a
// tensor of ivec4 / vec4-padded rows.
Expected<std::vector<int32_t>> download_coords(vk::Graph& g, vk::TensorId t, uint32_t rows, uint64_t first_row = 0);
Expected<std::vector<float>> download_rows(vk::Graph& g, vk::TensorId t, uint32_t rows, uint32_t channels,
                                           uint64_t first_row = 0);

}  // namespace ep::perception
