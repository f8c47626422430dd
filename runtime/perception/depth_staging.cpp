#include "embodied/perception/depth_staging.h"

namespace ep::perception {

void DepthStaging::plan(vk::GraphBuilder& g, uint32_t max_width, uint32_t max_height, uint32_t points_per_frame,
                        bool read_back) {
  cfg_.max_width = max_width;
  cfg_.max_height = max_height;
  cfg_.point_capacity = points_per_frame;
  words_ = g.tensor("depth staging", ops::depth_points_depth_bytes(cfg_), vk::MemoryCategory::kStaging);
  params_ = g.tensor("depth params", ops::depth_points_param_bytes(), vk::MemoryCategory::kStaging);
  if (read_back) points_out_ = g.tensor("points read-back", ops::depth_points_output_bytes(cfg_), vk::MemoryCategory::kStaging);
}

Status DepthStaging::record(vk::GraphBuilder& g, vk::View points, vk::View counts, const ops::DepthPointsCounters& c) const {
  ops::DepthPointsScratch ds{
      g.tensor("depth chunk counts", ops::DepthPointsScratch::chunk_bytes(cfg_), vk::MemoryCategory::kActivations),
      g.tensor("depth chunk prefix", ops::DepthPointsScratch::chunk_bytes(cfg_), vk::MemoryCategory::kActivations),
      g.tensor("depth scan blocks", ops::DepthPointsScratch::scan_block_bytes(cfg_), vk::MemoryCategory::kActivations)};
  return ops::record_depth_points(g, cfg_, words_, params_, ds, points, counts, c);
}

Status DepthStaging::encode(const FrameInput& f, ops::DepthPointsParamBlock* block) const {
  ops::DepthFrame df;
  df.width = f.depth_width;
  df.height = f.depth_height;
  df.fx = f.depth_cam2img[0];
  df.fy = f.depth_cam2img[5];
  df.cx = f.depth_cam2img[2];
  df.cy = f.depth_cam2img[6];
  df.world_from_camera = ops::world_from_camera(f.axis_align, f.cam2global);
  df.depth_shift = f.depth_shift;
  df.invalid_raw = f.invalid_depth;
  df.budget = cfg_.point_capacity;
  return ops::encode_depth_frame(cfg_, df, block);
}

Status DepthStaging::write(vk::Graph& graph, const FrameInput& f, const ops::DepthPointsParamBlock& block) const {
  EP_RETURN_IF_ERROR(graph.write(params_, &block, sizeof(block)));
  return graph.write(words_, f.depth, uint64_t(f.depth_width) * f.depth_height * 2);
}

}  // namespace ep::perception
