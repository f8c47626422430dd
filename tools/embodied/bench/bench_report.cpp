#include "tools/embodied/bench/bench_report.h"

#include <cinttypes>
#include <cstdio>
#include <algorithm>
#include <cmath>

#include "embodied/core/alloc_stats.h"
#include "embodied/io/json_writer.h"

namespace ep::cli {
namespace {

// The JSON keys of the device memory categories, in vk::MemoryCategory order.
constexpr const char* kCategories[] = {"weights", "activations", "state", "staging"};

double mib(uint64_t b) { return b / 1048576.0; }

// "latency_ms": {stage: {median, p95[, samples]}} for our stages and for the reference's.
void write_latency(io::JsonWriter& j, const std::vector<std::pair<std::string, Summary>>& stages, bool with_samples) {
  j.key("latency_ms");
  j.begin_object();
  for (const auto& [name, s] : stages) {
    j.key(name);
    j.begin_object();
    j.key("median"), j.number(s.median);
    j.key("p95"), j.number(s.p95);
    if (with_samples) j.key("samples"), j.unsigned_integer(s.n);
    j.end_object();
  }
  j.end_object();
}

// Our "total" stage (nullptr when there is none).
const Summary* total_latency(const BenchReport& r) {
  for (const auto& [name, s] : r.latency) {
    if (name == "total") return &s;
  }
  return nullptr;
}

void write_recompute(io::JsonWriter& j, const std::vector<RecomputeRow>& rows) {
  j.key("recompute_everything");
  j.begin_array();
  for (const RecomputeRow& r : rows) {
    j.begin_object();
    j.key("frames"), j.unsigned_integer(r.frames);
    j.key("total_ms"), j.number(r.total_ms);
    j.key("views_ms"), j.number(r.views_ms);
    j.key("answer_ms"), j.number(r.answer_ms);
    j.key("ours_ms"), j.number(r.ours_ms);
    j.key("ratio"), j.number(r.total_ms > 0 ? r.ours_ms / r.total_ms : 0.0);
    j.key("points"), j.unsigned_integer(r.points);
    j.key("voxels"), j.unsigned_integer(r.voxels);
    j.key("boxes"), j.unsigned_integer(r.boxes);
    j.key("answer_stages_ms");
    j.begin_object();
    for (const auto& [n, ms] : r.answer_stages) j.key(n), j.number(ms);
    j.end_object();
    j.end_object();
  }
  j.end_array();
}

void write_prompts(io::JsonWriter& j, const std::vector<PromptAnswer>& prompts) {
  j.key("prompts");
  j.begin_array();
  for (const PromptAnswer& p : prompts) {
    j.begin_object();
    j.key("prompt"), j.string(p.prompt);
    j.key("tokens");
    j.begin_array();
    for (int32_t id : p.tokens) j.integer(id);
    j.end_array();
    j.key("box");
    if (p.found) {
      j.begin_array();
      for (float v : p.box) j.number(v);
      j.end_array();
    } else {
      j.null();
    }
    j.key("score");
    if (p.found) j.number(p.score);
    else j.null();
    if (!p.error.empty()) j.key("error"), j.string(p.error);
    j.end_object();
  }
  j.end_array();
}

void write_reference(io::JsonWriter& j, const BenchReport& r, const ReferenceRun& ref) {
  j.key("reference");
  j.begin_object();
  j.key("answers"), j.unsigned_integer(ref.answers);
  if (r.task == "detect") j.key("boxes_last_answer"), j.unsigned_integer(ref.last_boxes);
  if (r.task == "occupancy") {
    j.key("occupied_cells_last_answer"), j.unsigned_integer(ref.last_occupied);
    if (r.cells_agree) j.key("cells_agree_last_answer"), j.number(*r.cells_agree);
  }
  if (r.task == "ground") write_prompts(j, ref.prompts);
  j.key("wall_s"), j.number(ref.wall_s);
  write_latency(j, ref.stages, false);
  j.end_object();
}

// The reference's figures for one of our stages (its NMS runs where our host_nms does).
const Summary* reference_stage(const ReferenceRun& ref, const std::string& name) {
  const std::string want = name == "host_nms" ? "nms" : name;
  for (const auto& [n, s] : ref.stages) {
    if (n == want) return &s;
  }
  return nullptr;
}

void print_latency(const BenchReport& r) {
  const ReferenceRun* ref = r.reference ? &*r.reference : nullptr;
  const char* per = r.task == "ground"      ? "per prompt after the scene state (ms, scene states after the first)"
                    : r.task == "occupancy" ? "per answer (ms, answers after the first)"
                                            : "per frame (ms, frames after the first)";
  std::printf("\nlatency %s%s\n", per, ref ? ", beside the PyTorch reference" : "");
  std::printf("  %-12s %10s %10s", "stage", "median", "p95");
  if (ref) std::printf("   %10s %10s", "ref median", "ref p95");
  std::printf("\n");
  for (const auto& [name, s] : r.latency) {
    std::printf("  %-12s %10.2f %10.2f", name.c_str(), s.median, s.p95);
    if (ref) {
      if (const Summary* rs = reference_stage(*ref, name)) std::printf("   %10.2f %10.2f", rs->median, rs->p95);
    }
    std::printf("\n");
  }
  if (!ref) return;
  for (const auto& [n, s] : ref->stages) {
    bool shown = n == "nms";
    for (const auto& [m, unused] : r.latency) shown = shown || m == n;
    if (!shown) std::printf("  %-12s %10s %10s   %10.2f %10.2f\n", n.c_str(), "", "", s.median, s.p95);
  }
  std::printf("  reference: %zu answers in %.1f s (it recomputes every view per answer)", ref->answers, ref->wall_s);
  if (r.task == "detect") std::printf("; boxes in the last answer: %zu (ours %zu)", ref->last_boxes, r.last_boxes);
  if (r.task == "occupancy") {
    std::printf("; occupied cells in the last answer: %u (ours %u)", ref->last_occupied, r.occupied_cells);
    if (r.cells_agree) std::printf(", %.2f %% of the cells agree", *r.cells_agree * 100);
  }
  std::printf("\n");
  for (size_t i = 0; i < r.prompts.size() && i < ref->prompts.size(); ++i) {
    const PromptAnswer &a = r.prompts[i], &b = ref->prompts[i];
    float d = 0;
    for (size_t k = 0; k < 9; ++k) d = std::max(d, std::fabs(a.box[k] - b.box[k]));
    std::printf("  prompt %zu: score %.4f (reference %.4f), top box max |diff| %.2e\n", i, a.score, b.score, d);
  }
}

}  // namespace

Status write_json_report(const BenchReport& r) {
  std::vector<char> buf(1 << 20);
  io::JsonWriter j(buf);
  j.begin_object();
  j.key("task"), j.string(r.task);
  j.key("source"), j.string(r.source);
  j.key("model"), j.string(r.model);
  j.key("mode"), j.string(r.mode);
  j.key("device"), j.string(r.device);
  j.key("fp16_weights"), j.raw(r.fp16_weights ? "true" : "false");
  j.key("frames"), j.unsigned_integer(r.frames);
  j.key("refused_frames"), j.unsigned_integer(r.refused);
  j.key("startup_ms"), j.number(r.startup_ms);
  j.key("first_frame_ms"), j.number(r.first_frame_ms);
  write_latency(j, r.latency, true);
  j.key("host_rss_bytes");
  j.begin_object();
  j.key("peak"), j.unsigned_integer(r.peak_rss);
  j.key("steady"), j.unsigned_integer(r.steady_rss);
  j.key("after_first_frame"), j.unsigned_integer(r.rss_after_first);
  j.end_object();
  j.key("host_arena_bytes"), j.unsigned_integer(r.host_arena);
  j.key("device_bytes");
  j.begin_object();
  for (int c = 0; c < vk::kCategoryCount; ++c) j.key(kCategories[c]), j.unsigned_integer(r.device_bytes.bytes[c]);
  j.key("total"), j.unsigned_integer(r.device_bytes.total());
  j.end_object();
  j.key("binary_bytes"), j.unsigned_integer(r.binary_bytes);
  j.key("allocations_after_startup");
  j.begin_object();
  j.key("heap"), j.unsigned_integer(r.heap_after_startup);
  j.key("vulkan"), j.unsigned_integer(r.vulkan_after_startup);
  j.key("heap_hooks_installed"), j.raw(r.heap_hooks_installed ? "true" : "false");
  j.end_object();
  j.key("driver_allocations_per_frame"), j.number(r.driver_allocations_per_frame);
  if (r.task == "detect") j.key("boxes_last_answer"), j.unsigned_integer(r.last_boxes);
  if (r.task == "occupancy") j.key("occupied_cells_last_answer"), j.unsigned_integer(r.occupied_cells);
  if (r.task == "ground") {
    j.key("visual_tokens"), j.unsigned_integer(r.visual_tokens);
    write_prompts(j, r.prompts);
  }
  j.key("voxels"), j.unsigned_integer(r.voxels);
  j.key("voxel_overflow"), j.unsigned_integer(r.voxel_overflow);
  if (r.task == "detect") {
    j.key("voxels_evicted"), j.unsigned_integer(r.voxels_evicted);
    j.key("full_recomputes"), j.unsigned_integer(r.full_recomputes);
  }
  if (r.full_recompute_total) {
    const Summary* ours = total_latency(r);
    j.key("against_full_recompute");
    j.begin_object();
    j.key("total_median_ms"), j.number(r.full_recompute_total->median);
    j.key("total_p95_ms"), j.number(r.full_recompute_total->p95);
    j.key("ratio_of_medians"),
        j.number(ours && r.full_recompute_total->median > 0 ? ours->median / r.full_recompute_total->median : 0.0);
    j.key("answers_differ"), j.unsigned_integer(r.answers_differ);
    j.end_object();
  }
  j.key("wall_s"), j.number(r.wall_s);
  if (!r.recompute.empty()) write_recompute(j, r.recompute);
  if (r.reference) write_reference(j, r, *r.reference);
  j.end_object();
  j.append("\n");
  if (j.overflowed()) return Status(StatusCode::kInternal, "the JSON report overflowed its buffer");
  std::fwrite(buf.data(), 1, j.size(), stdout);
  return Status::ok();
}

void print_report(const BenchReport& r) {
  const std::string task = r.task == "detect" ? "" : " --task " + r.task;
  std::printf("embodied bench%s: %s, %s mode, %" PRIu64 " frames (%" PRIu64 " refused) on %s\n", task.c_str(), r.source.c_str(),
              r.mode.c_str(),
              r.frames, r.refused, r.device.c_str());
  std::printf("model %s; start-up %.0f ms, first frame %.0f ms (pipelines compile at first use)\n", r.model.c_str(), r.startup_ms,
              r.first_frame_ms);
  print_latency(r);
  if (!r.recompute.empty()) {
    std::printf("\nrecompute-everything emulation (every view re-encoded, the network on all points) vs ours:\n");
    std::printf("  %6s %12s %12s %12s %12s %8s\n", "frame", "ours ms", "recompute", "views ms", "answer ms", "ratio");
    for (const RecomputeRow& rr : r.recompute) {
      std::printf("  %6u %12.1f %12.1f %12.1f %12.1f %8.3f\n", rr.frames, rr.ours_ms, rr.total_ms, rr.views_ms, rr.answer_ms,
                  rr.total_ms > 0 ? rr.ours_ms / rr.total_ms : 0.0);
    }
  }
  if (r.full_recompute_total) {
    const Summary* total = total_latency(r);
    const double ours = total ? total->median : 0;
    std::printf("\nagainst the full recompute on the same frames: total median %.2f ms (ours %.2f), p95 %.2f; ratio of "
                "medians %.3f; answers differing: %" PRIu64 "\n",
                r.full_recompute_total->median, ours, r.full_recompute_total->p95,
                r.full_recompute_total->median > 0 ? ours / r.full_recompute_total->median : 0.0, r.answers_differ);
  }
  if (r.task == "detect") std::printf("rolling map: %" PRIu64 " voxels evicted; %" PRIu64 " full recomputes; voxel overflow %" PRIu64 "\n",
              r.voxels_evicted, r.full_recomputes, r.voxel_overflow);
  std::printf("\nhost RSS: peak %.1f MiB, steady %.1f MiB (after the first frame %.1f MiB); host arena %.1f MiB\n",
              mib(r.peak_rss), mib(r.steady_rss), mib(r.rss_after_first), mib(r.host_arena));
  std::printf("device bytes:");
  for (int c = 0; c < vk::kCategoryCount; ++c) {
    std::printf(" %s %.1f MiB%s", kCategories[c], mib(r.device_bytes.bytes[c]), c + 1 < vk::kCategoryCount ? "," : "");
  }
  std::printf(" (total %.1f MiB)\n", mib(r.device_bytes.total()));
  std::printf("binary: %.1f MiB\n", mib(r.binary_bytes));
  std::printf("allocations after start-up: heap %" PRIu64 "%s, Vulkan %" PRIu64 "; driver allocations per frame %.1f\n",
              r.heap_after_startup, r.heap_hooks_installed ? "" : " (hooks not linked)", r.vulkan_after_startup,
              r.driver_allocations_per_frame);
}

Status write_per_frame(const std::string& path, const std::vector<FrameRow>& rows, size_t count,
                       const std::vector<std::string>& names) {
  std::FILE* f = std::fopen(path.c_str(), "w");
  if (!f) return Status::error(StatusCode::kIoError, "cannot write '%s'", path.c_str());
  std::vector<char> buf(64 * 1024);
  for (size_t r = 0; r < count; ++r) {
    const FrameRow& row = rows[r];
    io::JsonWriter j(buf);
    j.begin_object();
    j.key("frame"), j.integer(row.frame);
    j.key("points"), j.unsigned_integer(row.points);
    j.key("voxels"), j.unsigned_integer(row.voxels);
    j.key("boxes"), j.unsigned_integer(row.boxes);
    j.key("rss_bytes"), j.unsigned_integer(row.rss_bytes);
    j.key("head_rows");
    j.begin_array();
    for (uint32_t n : row.head_rows) j.unsigned_integer(n);
    j.end_array();
    j.key("rows_recomputed"), j.unsigned_integer(row.rows_recomputed);
    j.key("rows_total"), j.unsigned_integer(row.rows_total);
    j.key("voxels_evicted"), j.unsigned_integer(row.voxels_evicted);
    if (row.full_ms >= 0) {
      j.key("full_recompute_total_ms"), j.number(row.full_ms);
      j.key("same_answer"), j.raw(row.same_answer ? "true" : "false");
    }
    j.key("latency_ms");
    j.begin_object();
    for (size_t i = 0; i < names.size() && i < StageSamples::kMaxStages; ++i) {
      if (row.has_stage[i]) j.key(names[i]), j.number(row.stage_ms[i]);
    }
    j.key("total"), j.number(row.total_ms);
    j.end_object();
    j.end_object();
    j.append("\n");
    std::fwrite(buf.data(), 1, j.size(), f);
  }
  return std::fclose(f) == 0 ? Status::ok() : Status::error(StatusCode::kIoError, "writing '%s' failed", path.c_str());
}

}  // namespace ep::cli
