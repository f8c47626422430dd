// Language-grounded 3D perception (EmbodiedScan's SparseFeatureFusion3DGrounder) on the
// device: RGB-D frames with poses build the scene state; ground(prompt) names one object of it
// in words and gets its 9-DoF box.
//
//   auto gr = Grounder::create(ctx, kernels, model, DetectionMode::kContinuous, capacities, options);
//   gr->push_frame(frame);                         // continuous: the scene state after each frame
//   auto a = gr->ground("find the chair closest to the door");   // any number of prompts
//
// Scene state (per push_frame in continuous mode, per finish() in multi-view mode): the shared
// front end (perception/scene_encoder.h: ResNet50 base 16, MinkResNet34, view fusion), the
// MinkNeck (visual tokens, at most 1000 per pruned level), and everything of the decoder that
// does not depend on the prompt: the key position embedding and every layer's visual keys and
// values. Per prompt: the tokenizer on the host, RoBERTa and the text projection, query
// selection, the 6 decoder layers and the scores, in two recorded segments chosen by the
// prompt's length (buckets of 8, 16, 32, 64, 128 and 256 ids: padded ids are masked, so the
// answer equals the unpadded computation).
//
// Memory: everything is planned at create(); push_frame() and ground() make no heap or Vulkan
// allocation. A prompt of invalid UTF-8 is an error for that prompt alone; a prompt longer than
// 256 ids (with <s> and </s>) is cut to its first 254 pieces and says so (`truncated`).
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "embodied/core/status.h"
#include "embodied/model/model_file.h"
#include "embodied/perception/frame_capacities.h"
#include "embodied/perception/frame_counters.h"
#include "embodied/perception/frame_input.h"
#include "embodied/perception/latency_log.h"
#include "embodied/perception/pipeline_mode.h"
#include "embodied/vk/context.h"
#include "embodied/vk/graph.h"
#include "embodied/vk/kernel_cache.h"

namespace ep::perception {

struct GrounderCapacities {
  FrameCapacities scene;      // views, images, points and voxels of the scene front end
  uint32_t neck_rows = 200000;  // cap on the neck's generated and united rows per level
  uint32_t top_k = 10;          // boxes kept per prompt: the answer and the next top_k - 1
};

struct GrounderOptions {
  bool explicit_points = false;  // frames bring their points (a manifest's)
  bool fp16_weights = false;     // text encoder and decoder matmul weights as IEEE halves
  bool dump = false;             // keep the scene's intermediate tensors for write_dump()
  bool debug_decoder = false;    // keep every decoder layer's queries (tests)
  float map_radius = 0.f;        // continuous: the rolling map's radius (perception/detector.h)
  bool full_recompute = false;   // continuous: recompute every row each frame
};

struct GroundingBox {
  std::array<float, 9> box{};  // centre, size, ZXY Euler (alpha, beta, gamma)
  float score = 0;
  uint32_t token = 0;          // the query's visual token (row in tokens listed 3, 2, 1, 0)
};

// One prompt's answer; valid until the next ground().
struct GroundingResult {
  std::span<const int32_t> tokens;   // the ids fed to the encoder, <s> and </s> included
  bool truncated = false;
  bool found = false;                // false: no visual token to ground on
  GroundingBox best;
  std::span<const GroundingBox> next;  // the next boxes by score (top_k - 1 at most)
  uint32_t queries = 0;              // valid queries selected
  uint32_t bucket = 0;               // padded text length the prompt ran at
  double tokenizer_ms = 0, text_encoder_ms = 0, decoder_ms = 0, host_ms = 0;
  std::span<const StageTime> stages;  // device time of the prompt's stages, summed by name
};

struct GrounderMemory {
  uint64_t text_weight_bytes = 0;     // RoBERTa + text_feat_map
  uint64_t decoder_weight_bytes = 0;  // decoder, position embeddings, shared head
  uint64_t scene_cache_bytes = 0;     // key positions and per-layer visual keys / values
  uint64_t tokenizer_bytes = 0;       // tokenizer tables and scratch (host)
};

class Grounder {
 public:
  static Expected<std::unique_ptr<Grounder>> create(vk::Context& ctx, vk::KernelCache& kernels,
                                                    const model::ModelFile& model, DetectionMode mode,
                                                    const GrounderCapacities& capacities, const GrounderOptions& options);
  ~Grounder();

  // Continuous: updates the scene state. Multiview: stores the view.
  Status push_frame(const FrameInput& frame);
  // Multiview: the scene state of the views pushed since the last finish().
  Status finish();
  // Multiview: the whole scene's points (xyz rows, axis-aligned; a manifest's "points") for the
  // next finish(), used exactly as given instead of the views' points (SceneEncoder).
  Status set_scene_points(std::span<const float> xyz);
  bool has_scene() const;
  // Frame and point / voxel / token counts of the current scene state.
  int64_t scene_frame() const;
  bool scene_has_timestamp() const;
  double scene_timestamp() const;
  uint32_t scene_points() const;
  uint32_t scene_voxels() const;
  uint32_t visual_tokens() const;
  // Rows of the sparse levels of the scene state (the backbone's sets, the neck's levels) and
  // how many of them its last update recomputed.
  uint64_t scene_rows_total() const;
  uint64_t scene_rows_recomputed() const;
  std::span<const StageTime> scene_latency() const;

  // Grounds one prompt (UTF-8) on the current scene state. kInvalidArgument for invalid
  // UTF-8 (naming the byte), kFailedPrecondition before the first scene state.
  Expected<const GroundingResult*> ground(std::string_view prompt);

  const DetectorCounters& counters() const;
  const vk::Footprint& device_footprint() const;
  // GPU time per stage and kernel (vk::ContextOptions::profile_dispatches); empty when off.
  vk::ProfileReport profile_report() const;
  uint64_t host_bytes() const;
  const GrounderMemory& memory() const;
  uint32_t queries() const;
  // Intermediate tensors of the current scene state (docs/dump-names.md; options.dump).
  Status write_dump(const std::string& dir) const;

  // Tests: the device buffers of the last prompt.
  struct Debug {
    std::vector<float> enc_scores;                 // [tokens] selection score per visual token row
    std::vector<std::vector<float>> layer_query;   // per layer [queries][D]
    std::vector<std::vector<float>> layer_boxes;   // per layer [queries][12]
    std::vector<float> init_boxes, scores, boxes;  // [queries][12], [queries] logits, [queries][12]
    std::vector<uint32_t> source;                  // [queries] visual token rows (device layout)
    std::vector<int32_t> token_of_row;             // device row -> token index (-1: invalid row)
  };
  Expected<Debug> debug_last_prompt() const;
  // Tests (options.dump): the scene state's fused levels and its visual tokens per neck level
  // (coordinates [rows][3], features [rows][channels]), rows in device order.
  struct SceneRows {
    std::vector<int32_t> coords;
    std::vector<float> feats;
    uint32_t channels = 0;
  };
  Expected<std::array<SceneRows, 8>> debug_scene_state() const;  // fused levels 0..3, tokens 0..3

  struct Impl;

 private:
  explicit Grounder(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace ep::perception
