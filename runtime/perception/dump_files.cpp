#include "embodied/perception/dump_files.h"

#include <filesystem>

#include "embodied/io/npy.h"

namespace ep::perception {

Status make_dump_dir(const std::string& dir) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) return Status::error(StatusCode::kIoError, "cannot create '%s'", dir.c_str());
  return Status::ok();
}

Status write_f32(const std::string& path, std::vector<uint64_t> shape, const std::vector<float>& v) {
  return io::write_npy(path, io::NpyType::kFloat32, shape, v.data());
}

Status write_i32(const std::string& path, std::vector<uint64_t> shape, const std::vector<int32_t>& v) {
  return io::write_npy(path, io::NpyType::kInt32, shape, v.data());
}

Expected<std::vector<int32_t>> download_coords(vk::Graph& g, vk::TensorId t, uint32_t rows, uint64_t first_row) {
  std::vector<int32_t> c4(size_t(rows) * 4), c3(size_t(rows) * 3);
  if (rows) EP_RETURN_IF_ERROR(g.download(t, c4.data(), c4.size() * 4, first_row * 16));
  for (uint32_t r = 0; r < rows; ++r)
    for (int a = 0; a < 3; ++a) c3[r * 3 + a] = c4[r * 4 + a];
  return c3;
}

Expected<std::vector<float>> download_rows(vk::Graph& g, vk::TensorId t, uint32_t rows, uint32_t channels, uint64_t first_row) {
  const uint32_t c4 = (channels + 3) / 4;
  std::vector<float> p(size_t(rows) * c4 * 4), out(size_t(rows) * channels);
  if (rows) EP_RETURN_IF_ERROR(g.download(t, p.data(), p.size() * 4, first_row * c4 * 16));
  for (uint32_t r = 0; r < rows; ++r)
    for (uint32_t c = 0; c < channels; ++c) out[size_t(r) * channels + c] = p[size_t(r) * c4 * 4 + c];
  return out;
}

}  // namespace ep::perception
