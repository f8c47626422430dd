// OccupancyPredictor::write_dump: the last answer's intermediate tensors under the names of
// docs/dump-names.md (occupancy), so they compare file by file with the PyTorch reference's. A
// debugging path (it allocates); the tensors were copied out of the activation arena when the
// predictor was created with OccupancyOptions::dump.
#include <string>
#include <vector>

#include "embodied/ops/conv2d.h"
#include "embodied/ops/conv3d.h"
#include "embodied/perception/dump_files.h"
#include "embodied/perception/occupancy_impl.h"

namespace ep::perception {
namespace {

// A C4 volume of `channels` channels -> [C][X][Y][Z].
Status write_volume(vk::Graph& g, vk::TensorId t, uint64_t offset, uint32_t channels, std::array<uint32_t, 3> size,
                    const std::string& path) {
  const uint64_t cells = uint64_t(size[0]) * size[1] * size[2];
  std::vector<float> c4(ops::conv3d_volume_bytes(channels, size[0], size[1], size[2]) / 4), out(channels * cells);
  EP_RETURN_IF_ERROR(g.download(t, c4.data(), c4.size() * 4, offset));
  ops::c4_to_cxyz(channels, cells, c4.data(), out.data());
  return write_f32(path, {channels, size[0], size[1], size[2]}, out);
}

}  // namespace

Status OccupancyPredictor::write_dump(const std::string& dir) const {
  const Impl& d = *impl_;
  if (!d.opt.dump) return Status(StatusCode::kFailedPrecondition, "the predictor was created without dumps");
  EP_RETURN_IF_ERROR(make_dump_dir(dir));
  vk::Graph& g = *d.graph;
  const std::string p = dir + "/";
  const OccupancyGrid& grid = d.rules.grid;
  const auto size = grid.shape;
  const uint64_t cells = grid.cells();
  const std::span<const uint32_t> cnt = d.counts_host;

  // The grid and the image volume.
  {
    const std::vector<float> c4 = occupancy_cell_centres(d.rules);
    std::vector<float> c3(cells * 3);
    for (uint64_t i = 0; i < cells; ++i)
      for (int a = 0; a < 3; ++a) c3[i * 3 + a] = c4[i * 4 + a];
    EP_RETURN_IF_ERROR(write_f32(p + "grid_centres.npy", {size[0], size[1], size[2], 3}, c3));
  }
  const uint32_t F = d.fusion.channels;
  EP_RETURN_IF_ERROR(write_volume(g, d.dumps.image, 0, F, size, p + "image_volume.npy"));
  {
    std::vector<uint32_t> v(cells);
    EP_RETURN_IF_ERROR(g.download(d.views, v.data(), cells * 4));
    std::vector<int32_t> c(v.begin(), v.end());
    EP_RETURN_IF_ERROR(write_i32(p + "image_count.npy", {size[0], size[1], size[2]}, c));
  }
  {
    const nets::FeatureMap m = d.fpn->output_shape();
    std::vector<float> c4(m.bytes() / 4), out(size_t(m.channels) * m.height * m.width);
    EP_RETURN_IF_ERROR(g.download(d.dumps.p2, c4.data(), c4.size() * 4));
    ops::c4_to_nchw(1, m.channels, m.height, m.width, c4.data(), out.data());
    EP_RETURN_IF_ERROR(write_f32(p + "fpn_p2.npy", {m.channels, m.height, m.width}, out));
  }

  // Points (multi-view: the sampled cloud; continuous: this frame's inserted points).
  {
    const uint32_t n = d.answer.points;
    std::vector<float> pts(size_t(n) * 3);
    const auto* src = static_cast<const float*>(g.host_pointer(d.points_in));
    for (uint32_t i = 0; i < n; ++i)
      for (int a = 0; a < 3; ++a) pts[i * 3 + a] = src[size_t(i) * 4 + a];
    EP_RETURN_IF_ERROR(write_f32(p + (d.mode == OccupancyMode::kMultiview ? "points.npy" : "frame_points.npy"), {n, 3}, pts));
  }
  const nets::SparseTensor& l0 = d.voxels.rows();
  const uint32_t n0 = cnt[l0.count_index];
  EP_ASSIGN_OR_RETURN(auto ic, download_coords(g, l0.coords.tensor, n0));
  EP_RETURN_IF_ERROR(write_i32(p + "input_coords.npy", {n0, 3}, ic));
  EP_ASSIGN_OR_RETURN(auto ifs, download_rows(g, l0.feats.tensor, n0, 3));
  EP_RETURN_IF_ERROR(write_f32(p + "input_feats.npy", {n0, 3}, ifs));
  for (int l = 0; l < 4; ++l) {
    const nets::SparseTensor& sp = d.mink->outputs()[l];
    const uint32_t n = std::min(cnt[sp.count_index], sp.capacity);
    const std::string L = std::to_string(l);
    EP_ASSIGN_OR_RETURN(auto c, download_coords(g, d.dumps.sparse_coords[l], n));
    EP_RETURN_IF_ERROR(write_i32(p + "sparse_level" + L + "_coords.npy", {n, 3}, c));
    EP_ASSIGN_OR_RETURN(auto f, download_rows(g, d.dumps.sparse_feats[l], n, sp.channels));
    EP_RETURN_IF_ERROR(write_f32(p + "sparse_level" + L + "_feats.npy", {n, sp.channels}, f));
  }
  const uint32_t P = d.mink->outputs()[3].channels;
  EP_RETURN_IF_ERROR(write_volume(g, d.dumps.points, 0, P, size, p + "point_volume.npy"));
  EP_RETURN_IF_ERROR(write_volume(g, d.dumps.input, 0, F + P, size, p + "neck_input.npy"));

  // Neck, head, labels.
  const nets::ImVoxelNeck& nk = *d.neck;
  for (uint32_t i = 0; i < nk.levels(); ++i) {
    const std::string I = std::to_string(i);
    EP_RETURN_IF_ERROR(write_volume(g, d.dumps.x[i], 0, nk.level_channels(i), nk.level_size(i), p + "neck_x" + I + ".npy"));
    if (d.dumps.y[i] != vk::kNoTensor) {
      EP_RETURN_IF_ERROR(write_volume(g, d.dumps.y[i], 0, nk.level_channels(i), nk.level_size(i), p + "neck_y" + I + ".npy"));
    }
    if (d.dumps.up[i] != vk::kNoTensor) {
      EP_RETURN_IF_ERROR(
          write_volume(g, d.dumps.up[i], 0, nk.level_channels(i - 1), nk.level_size(i - 1), p + "neck_up" + I + ".npy"));
    }
  }
  EP_RETURN_IF_ERROR(write_volume(g, d.dumps.out0, 0, nk.spec().out_channels, size, p + "neck_out0.npy"));
  EP_RETURN_IF_ERROR(write_volume(g, d.dumps.logits, 0, d.head->classes(), size, p + "occ_logits.npy"));
  std::vector<int32_t> labels(d.labels.begin(), d.labels.end());
  return write_i32(p + "occ_labels.npy", {size[0], size[1], size[2]}, labels);
}

}  // namespace ep::perception
