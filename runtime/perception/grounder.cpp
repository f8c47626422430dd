// Grounder: planning (one graph: the scene segments with the neck and the decoder's scene part,
// then per text-length bucket a text-encoder segment and a decoder segment), the scene state
// per frame, and ground(): tokenizer, two segment runs, read-back and ranking on the host.
#include "embodied/perception/grounder.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <limits>

#include "embodied/core/host_arena.h"
#include "embodied/io/npy.h"
#include "embodied/nets/ground_decoder.h"
#include "embodied/nets/mink_neck.h"
#include "embodied/nets/text_encoder.h"
#include "embodied/ops/embedding.h"
#include "embodied/ops/ground_boxes.h"
#include "embodied/perception/model_source.h"
#include "embodied/perception/dump_files.h"
#include "embodied/perception/scene_encoder.h"
#include "embodied/perception/top_down_dump.h"
#include "embodied/text/bpe_tokenizer.h"

namespace ep::perception {
namespace {

using Clock = LatencyClock;
constexpr float kNegInf = -std::numeric_limits<float>::infinity();
constexpr uint32_t kMaxText = text::TokenIds::kCapacity;  // 256 ids
constexpr uint32_t kBuckets[] = {8, 16, 32, 64, 128, 256};
constexpr int kBucketCount = 6;

}  // namespace

struct Grounder::Impl {
  vk::Context* ctx = nullptr;
  vk::KernelCache* kernels = nullptr;
  DetectionMode mode = DetectionMode::kContinuous;
  GrounderCapacities cap;
  GrounderOptions opt;
  SceneOptions scene_options;
  uint32_t pad_id = 1, prune_budget = 1000, decoder_heads = 8, text_heads = 12, num_queries = 256;
  float text_eps = 1e-5f, min_size = 0.02f;

  SceneEncoder scene;
  std::unique_ptr<nets::MinkNeck> neck;
  std::unique_ptr<nets::TextEncoder> text;
  std::unique_ptr<nets::GroundDecoder> decoder;
  std::unique_ptr<text::BpeTokenizer> tokenizer;
  std::unique_ptr<vk::Graph> graph;
  vk::TensorId token_feats = vk::kNoTensor, token_coords = vk::kNoTensor, visual_mask = vk::kNoTensor;
  vk::TensorId text_ids = vk::kNoTensor, text_mask = vk::kNoTensor;
  std::array<uint32_t, kBucketCount> seg_text{}, seg_decoder{};
  uint32_t seg_quirk = 0;
  bool has_quirk_segment = false;
  uint32_t buckets = 0;  // buckets in use (those up to the longest prompt)

  HostArena arena;
  std::span<float> scores, boxes;
  std::span<uint32_t> source, order, id_words;
  std::span<float> mask_words;
  std::span<int32_t> token_of_row;
  std::span<GroundingBox> next;
  std::array<StageTime, 16> stages{};
  text::TokenIds ids;
  GroundingResult result;
  GrounderMemory memory;
  bool has_scene = false;
  uint32_t tokens_valid = 0;
  uint64_t rows_total = 0, rows_recomputed = 0;

  Status build(const model::ModelFile& model);
  Status scene_updated();
};

Status Grounder::Impl::build(const model::ModelFile& model) {
  ModelTensorSource src(model);
  vk::GraphBuilder g(*ctx, *kernels);
  nets::WeightStore store;
  nets::CountSlots slots;
  EP_RETURN_IF_ERROR(scene.load(g, store, src, slots, scene_options));

  EP_ASSIGN_OR_RETURN(nets::MinkNeckSpec nspec, nets::infer_mink_neck_spec(src));
  nspec.prune_budget = prune_budget;
  nspec.max_rows = cap.neck_rows;
  EP_ASSIGN_OR_RETURN(nets::MinkNeck n, nets::MinkNeck::load(g, store, src, nspec, scene.fused(), slots, opt.dump));
  neck = std::make_unique<nets::MinkNeck>(std::move(n));
  const uint32_t tokens = neck->token_capacity(), D = nspec.out_channels;

  EP_ASSIGN_OR_RETURN(nets::GroundDecoderSpec dspec, nets::infer_ground_decoder_spec(src));
  if (dspec.dims != D) return Status::error(StatusCode::kInvalidArgument, "decoder width %u, neck width %u", dspec.dims, D);
  dspec.heads = decoder_heads;
  dspec.queries = num_queries;
  dspec.tokens = tokens;
  dspec.voxel_size = scene_options.voxel_size;
  dspec.min_size = min_size;
  dspec.fp16 = opt.fp16_weights;
  dspec.debug = opt.debug_decoder;
  EP_ASSIGN_OR_RETURN(nets::GroundDecoder dec, nets::GroundDecoder::load(g, store, src, dspec, slots));
  decoder = std::make_unique<nets::GroundDecoder>(std::move(dec));

  EP_ASSIGN_OR_RETURN(nets::TextEncoderSpec tspec, nets::infer_text_encoder_spec(src));
  if (tspec.out_dims != D) return Status::error(StatusCode::kInvalidArgument, "text_feat_map width %u, decoder width %u", tspec.out_dims, D);
  if (tspec.positions < kMaxText + pad_id + 1) {
    return Status::error(StatusCode::kInvalidArgument, "%u text positions cannot hold %u ids", tspec.positions, kMaxText);
  }
  tspec.heads = text_heads;
  tspec.eps = text_eps;
  tspec.pad_id = pad_id;
  tspec.fp16 = opt.fp16_weights;
  EP_ASSIGN_OR_RETURN(nets::TextEncoder te, nets::TextEncoder::load(g, store, src, tspec));
  text = std::make_unique<nets::TextEncoder>(std::move(te));
  if (slots.size() > kCountWords) return Status(StatusCode::kInternal, "grounder: too many device counters");
  memory.text_weight_bytes = text->weight_bytes();
  memory.decoder_weight_bytes = decoder->weight_bytes();
  memory.scene_cache_bytes = decoder->cache_bytes() + uint64_t(tokens) * (D * 4 + 16 + 4);

  token_feats = g.tensor("visual tokens", uint64_t(tokens) * D * 4, vk::MemoryCategory::kState);
  token_coords = g.tensor("visual token coords", uint64_t(tokens) * 16, vk::MemoryCategory::kState);
  visual_mask = g.tensor("visual mask", uint64_t(tokens) * 4, vk::MemoryCategory::kStaging);
  text_ids = g.tensor("text ids", uint64_t(kMaxText) * 8, vk::MemoryCategory::kStaging);
  text_mask = g.tensor("text mask", uint64_t(kMaxText) * 4, vk::MemoryCategory::kStaging);

  EP_RETURN_IF_ERROR(scene.record(g, [&]() -> Status {
    g.begin_stage("neck");
    EP_RETURN_IF_ERROR(neck->record(g, scene.fused(), scene.counts(), token_feats, token_coords));
    g.begin_stage("decoder_scene");
    return decoder->record_scene(g, token_feats, token_coords);
  }));
  const uint32_t Q = decoder->queries();
  buckets = kBucketCount;
  for (int b = 0; b < kBucketCount; ++b) {
    const uint32_t rows = kBuckets[b];
    seg_text[b] = g.begin_segment("text");
    g.begin_stage("text_encoder");
    vk::View feats = g.tensor("text features", uint64_t(rows) * D * 4, vk::MemoryCategory::kActivations);
    EP_RETURN_IF_ERROR(text->record(g, rows, text_ids, text_mask, feats));
    seg_decoder[b] = g.begin_segment("decoder");
    g.begin_stage("decoder");
    EP_RETURN_IF_ERROR(decoder->record_prompt(g, rows, feats, text_mask, visual_mask, false, scene.counts()));
    if (rows == Q) {  // mmcv's key_pos fallback: a prompt of exactly as many ids as queries
      seg_quirk = g.begin_segment("decoder");
      g.begin_stage("decoder");
      EP_RETURN_IF_ERROR(decoder->record_prompt(g, rows, feats, text_mask, visual_mask, true, scene.counts()));
      has_quirk_segment = true;
    }
  }
  EP_ASSIGN_OR_RETURN(graph, g.build());
  store.release();

  // Host memory.
  size_t host = scene.host_bytes() + 4096;
  host += size_t(Q) * (4 + ops::kBoxRowFloats * 4 + 4 + 4) + 1024;
  host += size_t(kMaxText) * 12 + size_t(tokens) * 4 + size_t(cap.top_k) * sizeof(GroundingBox) + 1024;
  EP_ASSIGN_OR_RETURN(arena, HostArena::create(host + 65536));
  EP_ASSIGN_OR_RETURN(scores, arena.allocate_array<float>(Q, "grounding scores"));
  EP_ASSIGN_OR_RETURN(boxes, arena.allocate_array<float>(size_t(Q) * ops::kBoxRowFloats, "grounding boxes"));
  EP_ASSIGN_OR_RETURN(source, arena.allocate_array<uint32_t>(Q, "grounding query rows"));
  EP_ASSIGN_OR_RETURN(order, arena.allocate_array<uint32_t>(Q, "grounding order"));
  EP_ASSIGN_OR_RETURN(id_words, arena.allocate_array<uint32_t>(size_t(kMaxText) * 2, "text ids"));
  EP_ASSIGN_OR_RETURN(mask_words, arena.allocate_array<float>(kMaxText, "text mask"));
  EP_ASSIGN_OR_RETURN(token_of_row, arena.allocate_array<int32_t>(tokens, "token index"));
  EP_ASSIGN_OR_RETURN(next, arena.allocate_array<GroundingBox>(std::max<uint32_t>(cap.top_k, 1), "next boxes"));
  EP_RETURN_IF_ERROR(scene.attach(*graph, arena));

  // The tokenizer from the model file's blobs.
  EP_ASSIGN_OR_RETURN(auto vocab, model.blob("vocab.json"));
  EP_ASSIGN_OR_RETURN(auto merges, model.blob("merges.txt"));
  EP_ASSIGN_OR_RETURN(text::BpeTokenizer tok, text::BpeTokenizer::from_bytes(vocab, merges));
  tokenizer = std::make_unique<text::BpeTokenizer>(std::move(tok));
  if (tokenizer->pad_id() >= 0 && uint32_t(tokenizer->pad_id()) != pad_id) {
    return Status::error(StatusCode::kInvalidArgument, "the vocabulary's <pad> is %d, the model's %u", tokenizer->pad_id(), pad_id);
  }
  memory.tokenizer_bytes = tokenizer->scratch_bytes();
  return Status::ok();
}

// After a scene state: which device rows hold visual tokens, their mask and token numbering.
Status Grounder::Impl::scene_updated() {
  const std::span<const uint32_t> cnt = scene.counts_host();
  auto* mask = static_cast<float*>(graph->host_pointer(visual_mask));
  if (!mask) return Status(StatusCode::kInternal, "visual mask is not host-visible");
  const uint32_t tokens = neck->token_capacity();
  for (uint32_t r = 0; r < tokens; ++r) {
    mask[r] = kNegInf;
    token_of_row[r] = -1;
  }
  uint32_t index = 0;
  for (int l = 3; l >= 0; --l) {
    const uint32_t n = std::min(cnt[neck->count_index(l)], neck->capacity(l));
    for (uint32_t i = 0; i < n; ++i) {
      mask[neck->base(l) + i] = 0.f;
      token_of_row[neck->base(l) + i] = int32_t(index++);
    }
  }
  tokens_valid = index;
  has_scene = true;
  uint64_t neck_rows = 0;
  for (int l = 0; l < 4; ++l) neck_rows += cnt[neck->count_index(l)];
  const uint64_t backbone_rows = scene.backbone_rows();
  rows_total = backbone_rows + neck_rows;
  rows_recomputed = (scene.backbone_recomputed() ? backbone_rows : 0) + neck_rows;
  scene.counters().voxel_overflow = scene.overflow() + cnt[neck->top_down().overflow_index()];
  scene.add_stage_timings();
  scene.add_latency_total();
  return Status::ok();
}

Grounder::Grounder(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Grounder::~Grounder() = default;

Expected<std::unique_ptr<Grounder>> Grounder::create(vk::Context& ctx, vk::KernelCache& kernels,
                                                      const model::ModelFile& model, DetectionMode mode,
                                                      const GrounderCapacities& cap, const GrounderOptions& opt) {
  if (model.kind() != model::ModelKind::kGrounding) {
    return Status(StatusCode::kInvalidArgument, "the model file is not a grounding model");
  }
  auto impl = std::make_unique<Impl>();
  Impl& d = *impl;
  d.ctx = &ctx;
  d.kernels = &kernels;
  d.mode = mode;
  d.cap = cap;
  d.opt = opt;
  d.scene_options.mode = mode;
  d.scene_options.cap = cap.scene;
  d.scene_options.explicit_points = opt.explicit_points;
  d.scene_options.dump = opt.dump;
  d.scene_options.map_radius = opt.map_radius;
  d.scene_options.full_recompute = opt.full_recompute;
  EP_RETURN_IF_ERROR(scene_options_from_model(model, &d.scene_options));
  EP_ASSIGN_OR_RETURN(int64_t pad, hyper_int_or(model, "text.pad_token_id", 1));
  EP_ASSIGN_OR_RETURN(int64_t budget, hyper_int_or(model, "neck.pts_prune_threshold", 1000));
  EP_ASSIGN_OR_RETURN(int64_t dh, hyper_int_or(model, "decoder.num_heads", 8));
  EP_ASSIGN_OR_RETURN(int64_t th, hyper_int_or(model, "text.num_heads", 12));
  EP_ASSIGN_OR_RETURN(int64_t nq, hyper_int_or(model, "decoder.num_queries", 256));
  EP_ASSIGN_OR_RETURN(d.text_eps, hyper_float_or(model, "text.layer_norm_eps", 1e-5f));
  EP_ASSIGN_OR_RETURN(d.min_size, hyper_float_or(model, "head.min_size", 0.02f));
  if (model.hyper().find("head.box_coder")) {
    EP_ASSIGN_OR_RETURN(std::string coder, model.get_string("head.box_coder"));
    if (coder != "baseline") return Status::error(StatusCode::kUnsupported, "box coder '%s' (only 'baseline')", coder.c_str());
  }
  if (pad < 0 || budget <= 0 || dh <= 0 || th <= 0 || nq <= 0) return Status(StatusCode::kCorruptData, "grounding hyper-parameters out of range");
  d.pad_id = uint32_t(pad);
  d.prune_budget = uint32_t(budget);
  d.decoder_heads = uint32_t(dh);
  d.text_heads = uint32_t(th);
  d.num_queries = uint32_t(nq);
  EP_RETURN_IF_ERROR(d.build(model).with_context("planning the grounder"));
  return std::unique_ptr<Grounder>(new Grounder(std::move(impl)));
}

Status Grounder::push_frame(const FrameInput& f) {
  Impl& d = *impl_;
  EP_RETURN_IF_ERROR(d.scene.push_frame(f));
  return d.scene.continuous() ? d.scene_updated() : Status::ok();
}

Status Grounder::finish() {
  Impl& d = *impl_;
  EP_RETURN_IF_ERROR(d.scene.finish());
  return d.scene_updated();
}

Status Grounder::set_scene_points(std::span<const float> xyz) { return impl_->scene.set_scene_points(xyz); }

bool Grounder::has_scene() const { return impl_->has_scene; }
int64_t Grounder::scene_frame() const { return impl_->scene.answer_frame(); }
bool Grounder::scene_has_timestamp() const { return impl_->scene.answer_has_timestamp(); }
double Grounder::scene_timestamp() const { return impl_->scene.answer_timestamp(); }
uint32_t Grounder::scene_points() const { return impl_->has_scene ? impl_->scene.points() : 0; }
uint32_t Grounder::scene_voxels() const { return impl_->has_scene ? impl_->scene.voxels() : 0; }
uint32_t Grounder::visual_tokens() const { return impl_->tokens_valid; }
uint64_t Grounder::scene_rows_total() const { return impl_->rows_total; }
uint64_t Grounder::scene_rows_recomputed() const { return impl_->rows_recomputed; }
std::span<const StageTime> Grounder::scene_latency() const { return impl_->scene.latency(); }
const DetectorCounters& Grounder::counters() const { return impl_->scene.counters(); }
const vk::Footprint& Grounder::device_footprint() const { return impl_->graph->footprint(); }
vk::ProfileReport Grounder::profile_report() const { return impl_->graph->profile_report(); }
uint64_t Grounder::host_bytes() const { return impl_->arena.total_bytes(); }
const GrounderMemory& Grounder::memory() const { return impl_->memory; }
uint32_t Grounder::queries() const { return impl_->decoder->queries(); }

Expected<const GroundingResult*> Grounder::ground(std::string_view prompt) {
  Impl& d = *impl_;
  if (!d.has_scene) return Status(StatusCode::kFailedPrecondition, "no scene state yet: push frames first");
  const auto t0 = Clock::now();
  GroundingResult& r = d.result;
  r = GroundingResult{};
  EP_RETURN_IF_ERROR(d.tokenizer->encode(prompt, &d.ids));
  r.tokens = d.ids.view();
  r.truncated = d.ids.truncated;
  const uint32_t count = d.ids.count;
  int b = 0;
  while (b + 1 < kBucketCount && kBuckets[b] < count) ++b;
  const uint32_t rows = kBuckets[b];
  r.bucket = rows;
  for (uint32_t t = 0; t < rows; ++t) {
    d.id_words[t] = t < count ? uint32_t(d.ids.ids[t]) : d.pad_id;
    d.mask_words[t] = t < count ? 0.f : kNegInf;
  }
  ops::roberta_position_ids(d.id_words.data(), rows, d.pad_id, d.id_words.data() + rows);
  EP_RETURN_IF_ERROR(d.graph->write(d.text_ids, d.id_words.data(), uint64_t(rows) * 8));
  EP_RETURN_IF_ERROR(d.graph->write(d.text_mask, d.mask_words.data(), uint64_t(rows) * 4));
  r.tokenizer_ms = ms_since(t0);
  const auto t1 = Clock::now();
  EP_RETURN_IF_ERROR(d.graph->run(d.seg_text[b]));
  r.text_encoder_ms = ms_since(t1);
  const auto t2 = Clock::now();
  const uint32_t Q = d.decoder->queries();
  const bool quirk = d.has_quirk_segment && count == Q && rows == Q;
  EP_RETURN_IF_ERROR(d.graph->run(quirk ? d.seg_quirk : d.seg_decoder[b]));
  r.decoder_ms = ms_since(t2);
  const auto t3 = Clock::now();

  size_t ns = 0;
  const uint32_t seg_dec = quirk ? d.seg_quirk : d.seg_decoder[b];
  for (const vk::StageTiming& t : d.graph->timings()) {
    if ((t.segment != d.seg_text[b] && t.segment != seg_dec) || !(t.gpu_ms > 0)) continue;
    size_t i = 0;
    while (i < ns && std::strcmp(d.stages[i].name, t.name.c_str()) != 0) ++i;
    if (i == ns) {
      if (ns == d.stages.size()) continue;
      d.stages[ns++] = {t.name.c_str(), 0.0};
    }
    d.stages[i].ms += t.gpu_ms;
  }
  r.stages = std::span<const StageTime>(d.stages.data(), ns);
  const nets::GroundOutputs& out = d.decoder->outputs();
  EP_RETURN_IF_ERROR(d.scene.read_counts());
  EP_RETURN_IF_ERROR(d.graph->read(out.scores, d.scores.data(), uint64_t(Q) * 4));
  EP_RETURN_IF_ERROR(d.graph->read(out.boxes, d.boxes.data(), uint64_t(Q) * ops::kBoxRowFloats * 4));
  EP_RETURN_IF_ERROR(d.graph->read(out.source, d.source.data(), uint64_t(Q) * 4));
  const uint32_t selected = std::min(d.scene.counts_host()[out.selected_index], Q);
  const uint32_t tokens = d.neck->token_capacity();
  uint32_t valid = 0;
  for (uint32_t q = 0; q < selected; ++q) {
    if (d.scores[q] != kNegInf && d.source[q] < tokens && d.token_of_row[d.source[q]] >= 0) d.order[valid++] = q;
  }
  r.queries = valid;
  auto token = [&](uint32_t q) { return uint32_t(d.token_of_row[d.source[q]]); };
  auto better = [&](uint32_t a, uint32_t c) {
    return d.scores[a] != d.scores[c] ? d.scores[a] > d.scores[c] : token(a) < token(c);
  };
  const uint32_t k = std::min(valid, std::max<uint32_t>(d.cap.top_k, 1));
  std::partial_sort(d.order.begin(), d.order.begin() + k, d.order.begin() + valid, better);
  auto fill = [&](uint32_t q, GroundingBox* g) {
    for (int i = 0; i < 9; ++i) g->box[i] = d.boxes[size_t(q) * ops::kBoxRowFloats + i];
    g->score = 1.f / (1.f + std::exp(-d.scores[q]));
    g->token = token(q);
  };
  r.found = k > 0;
  if (r.found) fill(d.order[0], &r.best);
  for (uint32_t i = 1; i < k; ++i) fill(d.order[i], &d.next[i - 1]);
  r.next = std::span<const GroundingBox>(d.next.data(), k > 0 ? k - 1 : 0);
  r.host_ms = ms_since(t3);
  return &d.result;
}

Expected<Grounder::Debug> Grounder::debug_last_prompt() const {
  const Impl& d = *impl_;
  vk::Graph& g = *d.graph;
  const nets::GroundDecoder& dec = *d.decoder;
  const uint32_t Q = dec.queries(), D = dec.spec().dims, N = dec.spec().tokens;
  Debug out;
  if (dec.spec().debug) {
    out.enc_scores.resize(N);
    EP_RETURN_IF_ERROR(g.download(dec.debug_enc_scores(), out.enc_scores.data(), uint64_t(N) * 4));
    out.init_boxes.resize(size_t(Q) * ops::kBoxRowFloats);
    EP_RETURN_IF_ERROR(g.download(dec.debug_init_boxes(), out.init_boxes.data(), out.init_boxes.size() * 4));
    for (size_t l = 0; l < dec.debug_query().size(); ++l) {
      out.layer_query.emplace_back(size_t(Q) * D);
      EP_RETURN_IF_ERROR(g.download(dec.debug_query()[l], out.layer_query.back().data(), uint64_t(Q) * D * 4));
      out.layer_boxes.emplace_back(size_t(Q) * ops::kBoxRowFloats);
      EP_RETURN_IF_ERROR(g.download(dec.debug_boxes()[l], out.layer_boxes.back().data(), out.layer_boxes.back().size() * 4));
    }
  }
  out.scores.assign(d.scores.begin(), d.scores.end());
  out.boxes.assign(d.boxes.begin(), d.boxes.end());
  out.source.assign(d.source.begin(), d.source.end());
  out.token_of_row.assign(d.token_of_row.begin(), d.token_of_row.end());
  return out;
}

Expected<std::array<Grounder::SceneRows, 8>> Grounder::debug_scene_state() const {
  const Impl& d = *impl_;
  if (!d.has_scene) return Status(StatusCode::kFailedPrecondition, "no scene state yet");
  EP_ASSIGN_OR_RETURN(auto levels, d.scene.debug_fused_levels());
  std::array<SceneRows, 8> out;
  for (int l = 0; l < 4; ++l) out[l] = {std::move(levels[l].coords), std::move(levels[l].feats), levels[l].channels};
  const std::span<const uint32_t> cnt = d.scene.counts_host();
  const uint32_t D = d.decoder->spec().dims;
  for (int l = 0; l < 4; ++l) {
    const uint32_t c = std::min(cnt[d.neck->count_index(l)], d.neck->capacity(l));
    out[4 + l].channels = D;
    EP_ASSIGN_OR_RETURN(out[4 + l].feats, download_rows(*d.graph, d.token_feats, c, D, d.neck->base(l)));
    EP_ASSIGN_OR_RETURN(out[4 + l].coords, download_coords(*d.graph, d.token_coords, c, d.neck->base(l)));
  }
  return out;
}

Status Grounder::write_dump(const std::string& dir) const {
  const Impl& d = *impl_;
  if (!d.opt.dump) return Status(StatusCode::kFailedPrecondition, "the grounder was created without dumps");
  if (!d.has_scene) return Status(StatusCode::kFailedPrecondition, "no scene state yet");
  EP_RETURN_IF_ERROR(d.scene.write_dump(dir));
  vk::Graph& g = *d.graph;
  const std::span<const uint32_t> cnt = d.scene.counts_host();
  EP_RETURN_IF_ERROR(write_top_down_dump(g, cnt, d.neck->top_down(), "neck", dir));
  const std::string p = dir + "/";
  for (int l = 0; l < 4; ++l) {
    const nets::TopDownDump& hd = d.neck->top_down().dumps()[l];
    const uint32_t nr = cnt[hd.rows_count];
    std::vector<float> pred(size_t(nr) * 4), score(nr);
    EP_RETURN_IF_ERROR(g.download(hd.pred, pred.data(), pred.size() * 4));
    for (uint32_t r = 0; r < nr; ++r) score[r] = pred[size_t(r) * 4];
    const uint64_t shape[] = {nr, 1};
    EP_RETURN_IF_ERROR(io::write_npy(p + "neck_level" + std::to_string(l) + "_score.npy", io::NpyType::kFloat32, shape, score.data()));
  }
  // Visual tokens, key positions: levels 3, 2, 1, 0 back to back.
  const uint32_t D = d.decoder->spec().dims, n = d.tokens_valid;
  std::vector<float> feats, key_pos;
  std::vector<int32_t> coords, level;
  for (int l = 3; l >= 0; --l) {
    const uint32_t c = std::min(cnt[d.neck->count_index(l)], d.neck->capacity(l));
    EP_ASSIGN_OR_RETURN(auto f, download_rows(g, d.token_feats, c, D, d.neck->base(l)));
    EP_ASSIGN_OR_RETURN(auto k, download_rows(g, d.decoder->key_pos(), c, D, d.neck->base(l)));
    EP_ASSIGN_OR_RETURN(auto x, download_coords(g, d.token_coords, c, d.neck->base(l)));
    feats.insert(feats.end(), f.begin(), f.end());
    key_pos.insert(key_pos.end(), k.begin(), k.end());
    coords.insert(coords.end(), x.begin(), x.end());
    level.insert(level.end(), c, l);
  }
  const uint64_t sf[] = {n, D}, sc[] = {n, 3}, sl[] = {n};
  EP_RETURN_IF_ERROR(io::write_npy(p + "visual_feats.npy", io::NpyType::kFloat32, sf, feats.data()));
  EP_RETURN_IF_ERROR(io::write_npy(p + "key_pos.npy", io::NpyType::kFloat32, sf, key_pos.data()));
  EP_RETURN_IF_ERROR(io::write_npy(p + "visual_coords.npy", io::NpyType::kInt32, sc, coords.data()));
  return io::write_npy(p + "visual_level.npy", io::NpyType::kInt32, sl, level.data());
}

}  // namespace ep::perception
