// The model `embodied bench` runs without --model: a seeded random model of the task in the
// official checkpoint layout (as tools/demo.sh makes it), tiny or of the official width,
// generated once into a cache directory.
#pragma once

#include <string>

#include "embodied/core/status.h"

namespace ep::cli {

// `given` when not empty, else $EP_CACHE_DIR, $XDG_CACHE_HOME/embodied-perceptron,
// ~/.cache/embodied-perceptron.
std::string cache_dir(const std::string& given);

struct DefaultModel {
  std::string kind = "detection";  // detection | occupancy | grounding (tools/make_random_checkpoint.py)
  std::string width = "tiny";      // tiny | full
  std::string vocab;               // grounding: the tokenizer folder the converter embeds
};
// Makes DIR/<width>-<kind>-seed1.{epm,pth} unless both exist; sets their paths.
Status ensure_default_model(const std::string& dir, const DefaultModel& which, std::string* model, std::string* checkpoint);

}  // namespace ep::cli
