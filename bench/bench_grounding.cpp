// Per-prompt latency of the grounder on the device (tokenizer, text encoder, decoder) for
// prompts of given lengths, on the scene of a point file, and the memory of the text path.
//
//   bench_grounding --model FILE.epm --points POINTS.npy [--tokens 8,32,128] [--repeat R] [--fp16]
//
// POINTS.npy: float32 [N, 3] in the axis-aligned frame (e.g. a reference dump's points.npy);
// they are pushed as one frame with a synthetic image (the visual token count depends on the
// points only). Each length is run once to warm up, then R times; medians are printed, with
// the device time of each stage of the last run. Full-width runs belong here, not in CTest.
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "embodied/io/npy.h"
#include "embodied/model/model_file.h"
#include "embodied/perception/grounder.h"
#include "embodied/vk/context.h"
#include "embodied/vk/kernel_cache.h"

namespace {

using namespace ep;

int fail(const char* what, const Status& s) {
  std::fprintf(stderr, "bench_grounding: %s: %s\n", what, s.message());
  return 1;
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0.0 : v[v.size() / 2];
}

// "chair chair ..." has one id per word (plus <s> and </s>); grown until it has `ids` ids.
std::string prompt_of(uint32_t ids) {
  std::string s = "chair";
  for (uint32_t i = 3; i < ids; ++i) s += " chair";
  return s;
}

}  // namespace

int main(int argc, char** argv) {
  std::string model_path, points_path;
  std::vector<uint32_t> lengths = {8, 32, 128};
  int repeat = 3;
  bool fp16 = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> const char* { return i + 1 < argc ? argv[++i] : ""; };
    if (a == "--model") model_path = next();
    else if (a == "--points") points_path = next();
    else if (a == "--repeat") repeat = std::max(1, std::atoi(next()));
    else if (a == "--fp16") fp16 = true;
    else if (a == "--tokens") {
      lengths.clear();
      std::string v = next();
      for (size_t p = 0; p < v.size();) {
        const size_t c = v.find(',', p);
        lengths.push_back(uint32_t(std::atoi(v.substr(p, c - p).c_str())));
        p = c == std::string::npos ? v.size() : c + 1;
      }
    } else {
      std::fprintf(stderr, "usage: bench_grounding --model FILE --points POINTS.npy [--tokens 8,32,128] [--repeat R] [--fp16]\n");
      return 2;
    }
  }
  if (model_path.empty() || points_path.empty()) {
    std::fprintf(stderr, "bench_grounding: --model and --points are required\n");
    return 2;
  }
  auto model = model::ModelFile::open(model_path);
  if (!model) return fail("model", model.status());
  size_t rows = 0;
  auto pts = io::read_npy_matrix_f32(points_path, 3, &rows);
  if (!pts) return fail("points", pts.status());
  const uint32_t n = uint32_t(rows);

  auto ctx = vk::Context::create(vk::options_from_environment());
  if (!ctx) return fail("Vulkan", ctx.status());
  auto kernels = vk::KernelCache::create(**ctx);
  if (!kernels) return fail("Vulkan", kernels.status());
  perception::GrounderCapacities cap;
  cap.scene.window_views = 1;
  cap.scene.image_width = 64;
  cap.scene.image_height = 48;
  cap.scene.points_per_frame = n;
  cap.scene.voxels = n;
  perception::GrounderOptions opt;
  opt.explicit_points = true;
  opt.fp16_weights = fp16;
  auto gr = perception::Grounder::create(**ctx, **kernels, *model, perception::DetectionMode::kContinuous, cap, opt);
  if (!gr) return fail("grounder", gr.status());
  std::vector<uint8_t> bgr(64 * 48 * 3, 128);
  perception::FrameInput f;
  f.bgr = bgr.data();
  f.width = 64;
  f.height = 48;
  f.stride = 64 * 3;
  f.cam2img = {50, 0, 32, 0, 0, 50, 24, 0, 0, 0, 1, 0, 0, 0, 0, 1};
  f.depth_cam2img = f.cam2img;
  f.cam2global = {1, 0, 0, 0, 0, 0, 1, -2, 0, -1, 0, 1, 0, 0, 0, 1};
  f.points = pts->data();
  f.point_count = n;
  if (Status s = (*gr)->push_frame(f); !s.is_ok()) return fail("scene", s);

  std::printf("device: %s, model %s (%s), %u points, %u visual tokens, %u queries, weights %s\n",
              (*ctx)->device_name().c_str(), model_path.c_str(), std::string(model->variant()).c_str(), n,
              (*gr)->visual_tokens(), (*gr)->queries(), fp16 ? "fp16" : "fp32");
  std::printf("scene state (once per scene):");
  for (const perception::StageTime& t : (*gr)->scene_latency()) std::printf(" %s %.0f ms", t.name, t.ms);
  std::printf("\n\n%6s %7s %10s %14s %11s %10s  (median of %d)\n", "tokens", "bucket", "tokenizer", "text encoder",
              "decoder", "total", repeat);
  for (uint32_t L : lengths) {
    const std::string prompt = prompt_of(L);
    std::vector<double> tok, text, dec, total;
    const perception::GroundingResult* last = nullptr;
    for (int r = 0; r <= repeat; ++r) {
      auto res = (*gr)->ground(prompt);
      if (!res) return fail("ground", res.status());
      last = *res;
      if (r == 0) continue;  // warm-up
      tok.push_back(last->tokenizer_ms);
      text.push_back(last->text_encoder_ms);
      dec.push_back(last->decoder_ms);
      total.push_back(last->tokenizer_ms + last->text_encoder_ms + last->decoder_ms + last->host_ms);
    }
    std::printf("%6zu %7u %8.3f ms %11.1f ms %8.1f ms %7.1f ms\n", last->tokens.size(), last->bucket, median(tok),
                median(text), median(dec), median(total));
    std::printf("        stages:");
    for (const perception::StageTime& t : last->stages) std::printf(" %s %.1f", t.name, t.ms);
    std::printf(" (ms, device timestamps)\n");
  }
  vk::write_profile_report((*gr)->profile_report(), stderr);  // EP_PROFILE_DISPATCHES
  const vk::Footprint& fp = (*gr)->device_footprint();
  const perception::GrounderMemory& m = (*gr)->memory();
  auto mib = [](uint64_t b) { return double(b) / (1 << 20); };
  std::printf("\nfootprint: device %.1f MiB (weights %.1f, activations %.1f, state %.1f, staging %.1f), host arena %.1f MiB\n",
              mib(fp.total()), mib(fp.bytes[0]), mib(fp.bytes[1]), mib(fp.bytes[2]), mib(fp.bytes[3]),
              mib((*gr)->host_bytes()));
  std::printf("text path: text encoder weights %.1f MiB, decoder weights %.1f MiB, per-scene decoder cache %.1f MiB, "
              "tokenizer %.1f MiB (host); %u dispatches, %u barriers in all segments\n",
              mib(m.text_weight_bytes), mib(m.decoder_weight_bytes), mib(m.scene_cache_bytes), mib(m.tokenizer_bytes),
              fp.dispatches, fp.barriers);
  return 0;
}
