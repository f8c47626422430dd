// The model `embodied bench` runs without --model: a seeded random tiny detection model in the
// official checkpoint layout (as tools/demo.sh makes it), generated once into a cache directory.
#pragma once

#include <string>

#include "embodied/core/status.h"

namespace ep::cli {

// `given` when not empty, else $EP_CACHE_DIR, $XDG_CACHE_HOME/embodied-perceptron,
// ~/.cache/embodied-perceptron.
std::string cache_dir(const std::string& given);

// Makes DIR/tiny-detection-seed1.{epm,pth} unless both exist; sets their paths.
Status ensure_default_model(const std::string& dir, std::string* model, std::string* checkpoint);

}  // namespace ep::cli
