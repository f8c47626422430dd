#include "embodied/drivers/recorded/manifest_writer.h"

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <system_error>

namespace ep::drivers {
namespace {

std::string matrix_json(const Eigen::Matrix4d& m) {
  std::string s = "[";
  char buf[40];
  for (int r = 0; r < 4; ++r) {
    s += r ? ", [" : "[";
    for (int c = 0; c < 4; ++c) {
      std::snprintf(buf, sizeof buf, "%s%.17g", c ? ", " : "", m(r, c));
      s += buf;
    }
    s += "]";
  }
  return s + "]";
}

Status write_png(const std::string& path, const cv::Mat& image) {
  try {
    if (!cv::imwrite(path, image, {cv::IMWRITE_PNG_COMPRESSION, 1})) {
      return Status::error(StatusCode::kIoError, "cannot write '%s'", path.c_str());
    }
  } catch (const cv::Exception& e) {
    return Status::error(StatusCode::kIoError, "writing '%s': %s", path.c_str(), e.what());
  }
  return Status::ok();
}

}  // namespace

Status ManifestWriter::open(const std::string& dir, const std::string& name) {
  std::error_code ec;
  std::filesystem::create_directories(dir + "/color", ec);
  if (!ec) std::filesystem::create_directories(dir + "/depth", ec);
  if (ec) return Status::error(StatusCode::kIoError, "cannot create '%s': %s", dir.c_str(), ec.message().c_str());
  dir_ = dir;
  name_ = name;
  views_json_.clear();
  views_ = 0;
  depth_shift_ = 0;
  return Status::ok();
}

Status ManifestWriter::add(const Frame& f) {
  if (dir_.empty()) return Status(StatusCode::kFailedPrecondition, "manifest writer: open() first");
  if (!f.has_colour() || !f.has_depth()) {
    return Status::error(StatusCode::kInvalidArgument, "manifest writer: frame %llu needs colour and depth",
                         static_cast<unsigned long long>(f.index));
  }
  if (!f.has_pose()) {
    return Status::error(StatusCode::kInvalidArgument, "manifest writer: frame %llu has no pose",
                         static_cast<unsigned long long>(f.index));
  }
  if (views_ == 0) {
    depth_shift_ = f.depth_shift;
    axis_align_json_ = matrix_json(f.axis_align);
  } else if (f.depth_shift != depth_shift_ || matrix_json(f.axis_align) != axis_align_json_) {
    return Status(StatusCode::kUnsupported, "manifest writer: depth_shift and axis alignment must be the same for every frame");
  }
  char stem[32];
  std::snprintf(stem, sizeof stem, "%06llu.png", static_cast<unsigned long long>(f.index));
  const std::string colour = std::string("color/") + stem, depth = std::string("depth/") + stem;
  const cv::Mat bgr(int(f.colour_height), int(f.colour_width), CV_8UC3, const_cast<uint8_t*>(f.colour()));
  const cv::Mat d(int(f.depth_height), int(f.depth_width), CV_16UC1, const_cast<uint16_t*>(f.depth()));
  EP_RETURN_IF_ERROR(write_png(dir_ + "/" + colour, bgr));
  EP_RETURN_IF_ERROR(write_png(dir_ + "/" + depth, d));
  std::string v = views_ ? ",\n    {" : "\n    {";
  v += "\"image\": \"" + colour + "\", \"depth\": \"" + depth + "\",\n     \"cam2img\": " + matrix_json(f.cam2img) +
       ",\n     \"depth_cam2img\": " + matrix_json(f.depth_cam2img) + ",\n     \"cam2global\": " + matrix_json(f.cam2global);
  if (f.has_timestamp) {
    char ts[40];
    std::snprintf(ts, sizeof ts, "%.17g", f.timestamp);
    v += std::string(",\n     \"timestamp\": ") + ts;
  }
  v += "}";
  views_json_ += v;
  ++views_;
  return Status::ok();
}

Expected<std::string> ManifestWriter::finish() {
  if (!views_) return Status(StatusCode::kFailedPrecondition, "manifest writer: no views were added");
  const std::string path = dir_ + "/manifest.json";
  std::FILE* f = std::fopen(path.c_str(), "w");
  if (!f) return Status::error(StatusCode::kIoError, "cannot write '%s'", path.c_str());
  std::string name;
  for (char c : name_) {  // a plain JSON string: drop what would need escaping
    if (c != '"' && c != '\\' && static_cast<unsigned char>(c) >= 0x20) name += c;
  }
  const int ok = std::fprintf(f,
                              "{\n  \"format\": \"embodied-scene-manifest\",\n  \"version\": 1,\n  \"name\": \"%s\",\n"
                              "  \"axis_align_matrix\": %s,\n  \"depth_shift\": %.17g,\n  \"views\": [%s\n  ]\n}\n",
                              name.c_str(), axis_align_json_.c_str(), depth_shift_, views_json_.c_str());
  if (std::fclose(f) != 0 || ok < 0) return Status::error(StatusCode::kIoError, "writing '%s' failed", path.c_str());
  return path;
}

}  // namespace ep::drivers
