#include "embodied/drivers/recorded/manifest.h"

#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "embodied/drivers/recorded/text_numbers.h"

namespace ep::drivers {
namespace {

using nlohmann::json;

// A 4x4 matrix (or a 3x3, padded when allow_3x3) from nested lists of numbers.
Status read_matrix(const json& j, bool allow_3x3, Eigen::Matrix4d* out, const char* what, const char* key,
                   long view) {
  char where[96];
  if (view >= 0) std::snprintf(where, sizeof where, "views[%ld].%s", view, key);
  else std::snprintf(where, sizeof where, "%s", key);
  if (!j.is_array() || (j.size() != 4 && !(allow_3x3 && j.size() == 3)))
    return Status::error(StatusCode::kCorruptData, "%s: %s must be a %s matrix (a list of rows)", what, where,
                         allow_3x3 ? "3x3 or 4x4" : "4x4");
  const size_t n = j.size();
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  for (size_t r = 0; r < n; ++r) {
    const json& row = j[r];
    if (!row.is_array() || row.size() != n)
      return Status::error(StatusCode::kCorruptData, "%s: %s row %zu must hold %zu numbers", what, where, r, n);
    for (size_t c = 0; c < n; ++c) {
      if (!row[c].is_number())
        return Status::error(StatusCode::kCorruptData, "%s: %s[%zu][%zu] is not a number", what, where, r, c);
      const double v = row[c].get<double>();
      if (!std::isfinite(v))
        return Status::error(StatusCode::kCorruptData, "%s: %s[%zu][%zu] is not finite", what, where, r, c);
      m(long(r), long(c)) = v;
    }
  }
  *out = m;
  return Status::ok();
}

Status read_intrinsic(const json& j, Eigen::Matrix4d* out, const char* what, const char* key, long view) {
  EP_RETURN_IF_ERROR(read_matrix(j, true, out, what, key, view));
  const Eigen::Matrix4d& m = *out;
  if (!(m(0, 0) > 0) || !(m(1, 1) > 0) || m(2, 0) != 0 || m(2, 1) != 0 || m(2, 2) != 1)
    return Status::error(StatusCode::kCorruptData, "%s: %s%s is not a pinhole matrix with positive focal lengths", what,
                         view >= 0 ? "a view's " : "", key);
  return Status::ok();
}

Status read_path(const json& j, const std::string& base, std::string* out, const char* what, const char* key,
                 long view) {
  if (!j.is_string() || j.get_ref<const std::string&>().empty())
    return Status::error(StatusCode::kCorruptData, "%s: views[%ld].%s must be a non-empty string", what, view, key);
  const std::string& s = j.get_ref<const std::string&>();
  if (s.find('\0') != std::string::npos)
    return Status::error(StatusCode::kCorruptData, "%s: views[%ld].%s holds a NUL byte", what, view, key);
  std::filesystem::path p(s);
  *out = p.is_absolute() ? s : (std::filesystem::path(base) / p).string();
  return Status::ok();
}

Expected<RecordedSequence> parse(const json& doc, const std::string& base, const char* what) {
  if (!doc.is_object()) return Status::error(StatusCode::kCorruptData, "%s: the manifest must be a JSON object", what);
  auto format = doc.find("format");
  if (format == doc.end() || !format->is_string() || format->get_ref<const std::string&>() != "embodied-scene-manifest")
    return Status::error(StatusCode::kCorruptData, "%s: \"format\" must be \"embodied-scene-manifest\"", what);
  auto version = doc.find("version");
  if (version == doc.end() || !version->is_number_integer() || version->get<long long>() != 1)
    return Status::error(StatusCode::kUnsupported, "%s: only \"version\": 1 is supported", what);
  RecordedSequence seq;
  seq.kind = "manifest";
  if (auto it = doc.find("name"); it != doc.end()) {
    if (!it->is_string()) return Status::error(StatusCode::kCorruptData, "%s: \"name\" must be a string", what);
    seq.name = it->get<std::string>();
  }
  if (auto it = doc.find("axis_align_matrix"); it != doc.end()) {
    Eigen::Matrix4d a;
    EP_RETURN_IF_ERROR(read_matrix(*it, false, &a, what, "axis_align_matrix", -1));
    seq.axis_align = a;
  } else {
    seq.axis_align = Eigen::Matrix4d::Identity();
  }
  auto shift = doc.find("depth_shift");
  if (shift == doc.end() || !shift->is_number() || !(shift->get<double>() > 0) || !std::isfinite(shift->get<double>()))
    return Status::error(StatusCode::kCorruptData, "%s: \"depth_shift\" (depth units per metre) must be a positive number",
                         what);
  seq.depth_shift = float(shift->get<double>());
  std::optional<Eigen::Matrix4d> scene_k, scene_kd;
  if (auto it = doc.find("cam2img"); it != doc.end()) {
    Eigen::Matrix4d k;
    EP_RETURN_IF_ERROR(read_intrinsic(*it, &k, what, "cam2img", -1));
    scene_k = k;
  }
  if (auto it = doc.find("depth_cam2img"); it != doc.end()) {
    Eigen::Matrix4d k;
    EP_RETURN_IF_ERROR(read_intrinsic(*it, &k, what, "depth_cam2img", -1));
    scene_kd = k;
  }
  if (auto it = doc.find("points"); it != doc.end()) {
    if (!it->is_string() || it->get_ref<const std::string&>().empty())
      return Status::error(StatusCode::kCorruptData, "%s: \"points\" must be a path", what);
    const std::string s = it->get<std::string>();
    seq.scene_points_path = std::filesystem::path(s).is_absolute() ? s : (std::filesystem::path(base) / s).string();
  }
  auto views = doc.find("views");
  if (views == doc.end() || !views->is_array() || views->empty())
    return Status::error(StatusCode::kCorruptData, "%s: \"views\" must be a non-empty list", what);
  double last_t = -INFINITY;
  for (size_t i = 0; i < views->size(); ++i) {
    const json& v = (*views)[i];
    const long vi = long(i);
    if (!v.is_object()) return Status::error(StatusCode::kCorruptData, "%s: views[%zu] must be an object", what, i);
    RecordedView view;
    auto image = v.find("image");
    auto depth = v.find("depth");
    if (image == v.end() || depth == v.end())
      return Status::error(StatusCode::kCorruptData, "%s: views[%zu] needs \"image\" and \"depth\"", what, i);
    EP_RETURN_IF_ERROR(read_path(*image, base, &view.colour_path, what, "image", vi));
    EP_RETURN_IF_ERROR(read_path(*depth, base, &view.depth_path, what, "depth", vi));
    if (auto it = v.find("cam2img"); it != v.end()) {
      EP_RETURN_IF_ERROR(read_intrinsic(*it, &view.cam2img, what, "cam2img", vi));
    } else if (scene_k) {
      view.cam2img = *scene_k;
    } else {
      return Status::error(StatusCode::kCorruptData, "%s: views[%zu] has no cam2img and the scene gives none", what, i);
    }
    if (auto it = v.find("depth_cam2img"); it != v.end()) {
      EP_RETURN_IF_ERROR(read_intrinsic(*it, &view.depth_cam2img, what, "depth_cam2img", vi));
    } else {
      view.depth_cam2img = scene_kd ? *scene_kd : view.cam2img;
    }
    auto pose = v.find("cam2global");
    if (pose == v.end()) return Status::error(StatusCode::kCorruptData, "%s: views[%zu] needs \"cam2global\"", what, i);
    EP_RETURN_IF_ERROR(read_matrix(*pose, false, &view.cam2global, what, "cam2global", vi));
    view.has_pose = true;  // validated per frame: a bad pose is rejected for that frame only
    if (auto it = v.find("timestamp"); it != v.end()) {
      if (!it->is_number() || !std::isfinite(it->get<double>()))
        return Status::error(StatusCode::kCorruptData, "%s: views[%zu].timestamp must be a number", what, i);
      view.timestamp = it->get<double>();
      if (view.timestamp < last_t)
        return Status::error(StatusCode::kCorruptData, "%s: views[%zu].timestamp %.6f decreases", what, i,
                             view.timestamp);
      last_t = view.timestamp;
    } else {
      view.timestamp = double(i) / 30.0;
    }
    if (auto it = v.find("points"); it != v.end())
      EP_RETURN_IF_ERROR(read_path(*it, base, &view.points_path, what, "points", vi));
    seq.views.push_back(std::move(view));
  }
  return seq;
}

}  // namespace

Expected<RecordedSequence> parse_manifest(std::string_view json_text, const std::string& base_dir, const char* what) {
  try {
    const json doc = json::parse(json_text.begin(), json_text.end(), nullptr, /*allow_exceptions=*/false);
    if (doc.is_discarded()) return Status::error(StatusCode::kCorruptData, "%s: not valid JSON", what);
    return parse(doc, base_dir, what);
  } catch (const std::exception& e) {
    return Status::error(StatusCode::kCorruptData, "%s: %s", what, e.what());
  }
}

Expected<RecordedSequence> read_manifest(const std::string& path) {
  EP_ASSIGN_OR_RETURN(std::string text, text::read_text_file(path));
  const std::string base = std::filesystem::path(path).parent_path().string();
  return parse_manifest(text, base.empty() ? "." : base, path.c_str());
}

}  // namespace ep::drivers
