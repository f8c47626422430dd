// ManifestWriter: writes frames as a scene manifest (docs/scene-manifest.md, version 1) with
// lossless PNG images, so that another reader (the PyTorch reference, `manifest:` sources)
// sees exactly the frames a source delivered (for example the generated synthetic: room).
//
//   ManifestWriter w;
//   w.open(dir, "synthetic");   // creates dir
//   w.add(frame);               // per frame: DIR/color/NNNNNN.png, DIR/depth/NNNNNN.png
//   w.finish();                 // DIR/manifest.json
//
// Matrices are written with 17 significant digits (they read back to the same doubles).
// Start-up tool: it allocates freely; do not use it inside a frame loop.
#pragma once

#include <string>

#include "embodied/core/status.h"
#include "embodied/drivers/frame.h"

namespace ep::drivers {

class ManifestWriter {
 public:
  Status open(const std::string& dir, const std::string& name);
  // The frame needs colour and depth (16-bit, frame.depth_shift units per metre) and a pose.
  Status add(const Frame& frame);
  // Writes manifest.json; returns its path.
  Expected<std::string> finish();
  size_t views() const { return views_; }

 private:
  std::string dir_, name_, views_json_, axis_align_json_;
  double depth_shift_ = 0;
  size_t views_ = 0;
};

}  // namespace ep::drivers
