#include "embodied/drivers/recorded/layouts.h"

#include <algorithm>
#include <filesystem>
#include <system_error>

#include "embodied/core/log.h"
#include "embodied/drivers/pose/convention.h"
#include "embodied/drivers/pose/tum_trajectory.h"
#include "embodied/drivers/recorded/matrix_text.h"
#include "embodied/drivers/recorded/text_numbers.h"

namespace fs = std::filesystem;

namespace ep::drivers {
namespace {

bool path_exists(const fs::path& p) {
  std::error_code ec;
  return fs::exists(p, ec);
}

Status require_dir(const std::string& dir, const char* kind) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec))
    return Status::error(StatusCode::kNotFound, "%s:%s: no such directory", kind, dir.c_str());
  return Status::ok();
}

std::string folder_name(const std::string& dir) {
  fs::path p = fs::path(dir).lexically_normal();
  if (p.filename().empty()) p = p.parent_path();
  return p.filename().string();
}

// Files in `dir` as (number, path) for names "<prefix><digits><suffix>", sorted by number.
std::vector<std::pair<long long, std::string>> numbered_files(const fs::path& dir, const std::string& prefix,
                                                              const std::string& suffix) {
  std::vector<std::pair<long long, std::string>> out;
  std::error_code ec;
  for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    const std::string name = it->path().filename().string();
    if (name.size() <= prefix.size() + suffix.size() || name.compare(0, prefix.size(), prefix) != 0 ||
        name.compare(name.size() - suffix.size(), suffix.size(), suffix) != 0)
      continue;
    long long n = 0;
    if (!text::parse_int64(std::string_view(name).substr(prefix.size(), name.size() - prefix.size() - suffix.size()), &n))
      continue;
    out.emplace_back(n, it->path().string());
  }
  std::sort(out.begin(), out.end());
  return out;
}

std::string first_existing(const fs::path& dir, std::initializer_list<const char*> names) {
  for (const char* n : names)
    if (path_exists(dir / n)) return (dir / n).string();
  return {};
}

}  // namespace

// ---------------------------------------------------------------- frames: (7-Scenes / 3DMatch)
// Discovery follows the rule shared with the reference (tools/reference/NOTES.md section 1.1).
namespace {

struct FrameFiles {
  long long number;
  std::string digits;
  std::string colour;
};

// frame-<digits>.color.{jpg,png} directly in `folder`, by number; .jpg wins over .png.
std::vector<FrameFiles> colour_frames_in(const fs::path& folder) {
  std::vector<FrameFiles> found;
  std::error_code ec;
  for (fs::directory_iterator it(folder, ec), end; !ec && it != end; it.increment(ec)) {
    const std::string name = it->path().filename().string();
    static const std::string prefix = "frame-";
    if (name.size() < prefix.size() + 11 || name.compare(0, prefix.size(), prefix) != 0) continue;
    const size_t dot = name.find('.', prefix.size());
    if (dot == std::string::npos || dot == prefix.size()) continue;
    const std::string digits = name.substr(prefix.size(), dot - prefix.size());
    const std::string rest = name.substr(dot);
    if (rest != ".color.jpg" && rest != ".color.png") continue;
    if (!std::all_of(digits.begin(), digits.end(), [](char c) { return c >= '0' && c <= '9'; })) continue;
    long long n = 0;
    if (!text::parse_int64(digits, &n)) continue;
    auto same = std::find_if(found.begin(), found.end(), [&](const FrameFiles& f) { return f.number == n; });
    if (same == found.end()) found.push_back({n, digits, it->path().string()});
    else if (rest == ".color.jpg") *same = {n, digits, it->path().string()};
  }
  std::sort(found.begin(), found.end(), [](const FrameFiles& a, const FrameFiles& b) { return a.number < b.number; });
  return found;
}

}  // namespace

Expected<RecordedSequence> describe_frames_dir(const std::string& dir) {
  EP_RETURN_IF_ERROR(require_dir(dir, "frames"));
  RecordedSequence seq;
  seq.kind = "frames";
  seq.name = folder_name(dir);
  seq.invalid_depth = kSevenScenesInvalidDepth;
  seq.has_timestamps = false;
  const fs::path root(dir);
  std::vector<fs::path> folders;
  if (!colour_frames_in(root).empty()) {
    folders.push_back(root);
  } else {
    std::error_code ec;
    for (fs::directory_iterator it(root, ec), end; !ec && it != end; it.increment(ec)) {
      std::error_code ec2;
      if (it->path().filename().string().rfind("seq-", 0) == 0 && it->is_directory(ec2)) folders.push_back(it->path());
    }
    std::sort(folders.begin(), folders.end(),
              [](const fs::path& a, const fs::path& b) { return a.filename().string() < b.filename().string(); });
  }
  for (const fs::path& folder : folders) {
    for (const FrameFiles& f : colour_frames_in(folder)) {
      RecordedView v;
      v.colour_path = f.colour;
      v.depth_path = (folder / ("frame-" + f.digits + ".depth.png")).string();
      v.pose_path = (folder / ("frame-" + f.digits + ".pose.txt")).string();
      for (const std::string* p : {&v.depth_path, &v.pose_path}) {
        std::error_code ec;
        if (!fs::is_regular_file(*p, ec))
          return Status::error(StatusCode::kNotFound, "frames:%s: %s has no %s", dir.c_str(), f.colour.c_str(),
                               fs::path(*p).filename().c_str());
      }
      v.timestamp = double(seq.views.size()) / kRecordedFrameRateHz;  // nominal: the layout has none
      seq.views.push_back(std::move(v));
    }
  }
  if (seq.views.empty())
    return Status::error(StatusCode::kNotFound, "frames:%s: no frame-XXXXXX.color.jpg|png flat or in seq-*/", dir.c_str());
  const std::string k_path = (root / "camera-intrinsics.txt").string();
  if (!path_exists(k_path))
    return Status::error(StatusCode::kNotFound, "frames:%s: camera-intrinsics.txt is missing", dir.c_str());
  EP_ASSIGN_OR_RETURN(Eigen::Matrix4d k, read_intrinsics_file(k_path));
  for (RecordedView& v : seq.views) v.cam2img = v.depth_cam2img = k;
  if (path_exists(root / "gravity-direction.txt")) {
    EP_ASSIGN_OR_RETURN(Eigen::Vector3d g, read_vector3_file((root / "gravity-direction.txt").string()));
    seq.gravity = g;  // validated (finite, non-zero) when the alignment is built
  }
  return seq;
}

// ---------------------------------------------------------------- scannet:
namespace {

// ScanNet's <scene>.txt: "axisAlignment = m00 m01 ... m33".
bool read_scannet_axis_alignment(const fs::path& dir, Eigen::Matrix4d* out) {
  std::error_code ec;
  for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    if (it->path().extension() != ".txt") continue;
    Expected<std::string> s = text::read_text_file(it->path().string(), 1 << 20);
    if (!s.has_value()) continue;
    text::LineReader lines(*s);
    std::string_view line;
    while (lines.next(&line)) {
      line = text::trim(line);
      if (line.rfind("axisAlignment", 0) != 0) continue;
      const size_t eq = line.find('=');
      if (eq == std::string_view::npos) continue;
      double v[16];
      int count = 0;
      if (!text::parse_numbers(line.substr(eq + 1), v, 16, &count) || count != 16) continue;
      for (int i = 0; i < 16; ++i) (*out)(i / 4, i % 4) = v[i];
      return true;
    }
  }
  return false;
}

}  // namespace

Expected<RecordedSequence> describe_scannet_dir(const std::string& dir) {
  EP_RETURN_IF_ERROR(require_dir(dir, "scannet"));
  const fs::path root(dir);
  RecordedSequence seq;
  seq.kind = "scannet";
  seq.name = folder_name(dir);
  const std::string kc = first_existing(root / "intrinsic", {"intrinsic_color.txt"});
  const std::string kd = first_existing(root / "intrinsic", {"intrinsic_depth.txt"});
  if (kc.empty() && kd.empty())
    return Status::error(StatusCode::kNotFound, "scannet:%s: intrinsic/intrinsic_color.txt is missing", dir.c_str());
  EP_ASSIGN_OR_RETURN(Eigen::Matrix4d k_colour, read_intrinsics_file(kc.empty() ? kd : kc));
  EP_ASSIGN_OR_RETURN(Eigen::Matrix4d k_depth, read_intrinsics_file(kd.empty() ? kc : kd));
  if (path_exists(root / "axis_align_matrix.txt")) {
    EP_ASSIGN_OR_RETURN(Eigen::Matrix4d a, read_matrix4_file((root / "axis_align_matrix.txt").string()));
    seq.axis_align = a;
  } else {
    Eigen::Matrix4d a;
    if (read_scannet_axis_alignment(root, &a)) seq.axis_align = a;
  }
  auto colours = numbered_files(root / "color", "", ".jpg");
  if (colours.empty()) colours = numbered_files(root / "color", "", ".png");
  const auto depths = numbered_files(root / "depth", "", ".png");
  if (depths.empty() && colours.empty())
    return Status::error(StatusCode::kNotFound, "scannet:%s: no color/N.jpg or depth/N.png files", dir.c_str());
  std::vector<long long> numbers;
  for (auto& [n, p] : colours) numbers.push_back(n);
  for (auto& [n, p] : depths) numbers.push_back(n);
  std::sort(numbers.begin(), numbers.end());
  numbers.erase(std::unique(numbers.begin(), numbers.end()), numbers.end());
  auto find = [](const std::vector<std::pair<long long, std::string>>& v, long long n) -> std::string {
    auto it = std::lower_bound(v.begin(), v.end(), std::make_pair(n, std::string()));
    return it != v.end() && it->first == n ? it->second : std::string();
  };
  for (long long n : numbers) {
    RecordedView v;
    v.colour_path = find(colours, n);
    v.depth_path = find(depths, n);
    const fs::path pose = root / "pose" / (std::to_string(n) + ".txt");
    if (path_exists(pose)) v.pose_path = pose.string();
    v.cam2img = k_colour;
    v.depth_cam2img = k_depth;
    v.timestamp = double(n) / kRecordedFrameRateHz;
    seq.views.push_back(std::move(v));
  }
  return seq;
}

// ---------------------------------------------------------------- tum:
Expected<std::vector<TumListEntry>> parse_tum_list(std::string_view text, const char* what) {
  std::vector<TumListEntry> out;
  text::LineReader lines(text);
  std::string_view line;
  while (lines.next(&line)) {
    if (text::is_blank_or_comment(line)) continue;
    text::FieldReader f(line);
    std::string_view ts, path, extra;
    TumListEntry e;
    if (!f.next(&ts) || !f.next(&path) || f.next(&extra) || !text::parse_double(ts, &e.timestamp) ||
        !std::isfinite(e.timestamp))
      return Status::error(StatusCode::kCorruptData, "%s: line %zu: 'timestamp path' expected", what,
                           lines.line_number());
    e.path = std::string(path);
    out.push_back(std::move(e));
  }
  return out;
}

std::vector<std::pair<size_t, size_t>> associate_by_time(const std::vector<double>& a, const std::vector<double>& b,
                                                         double max_diff) {
  struct Candidate {
    double diff;
    size_t i, j;
  };
  std::vector<Candidate> candidates;
  for (size_t i = 0; i < a.size(); ++i) {
    // b is searched around the insertion point only (both lists are time-sorted in practice).
    auto it = std::lower_bound(b.begin(), b.end(), a[i] - max_diff);
    for (; it != b.end() && *it <= a[i] + max_diff; ++it)
      candidates.push_back({std::abs(*it - a[i]), i, size_t(it - b.begin())});
  }
  std::sort(candidates.begin(), candidates.end(), [](const Candidate& x, const Candidate& y) {
    return x.diff != y.diff ? x.diff < y.diff : (x.i != y.i ? x.i < y.i : x.j < y.j);
  });
  std::vector<char> used_a(a.size(), 0), used_b(b.size(), 0);
  std::vector<std::pair<size_t, size_t>> out;
  for (const Candidate& c : candidates) {
    if (used_a[c.i] || used_b[c.j]) continue;
    used_a[c.i] = used_b[c.j] = 1;
    out.emplace_back(c.i, c.j);
  }
  std::sort(out.begin(), out.end());
  return out;
}

Expected<RecordedSequence> describe_tum_dir(const std::string& dir) {
  EP_RETURN_IF_ERROR(require_dir(dir, "tum"));
  const fs::path root(dir);
  RecordedSequence seq;
  seq.kind = "tum";
  seq.name = folder_name(dir);
  seq.depth_shift = kTumDepthShift;
  const std::string rgb_txt = (root / "rgb.txt").string(), depth_txt = (root / "depth.txt").string();
  EP_ASSIGN_OR_RETURN(std::string rgb_text, text::read_text_file(rgb_txt));
  EP_ASSIGN_OR_RETURN(std::string depth_text, text::read_text_file(depth_txt));
  EP_ASSIGN_OR_RETURN(std::vector<TumListEntry> rgb, parse_tum_list(rgb_text, rgb_txt.c_str()));
  EP_ASSIGN_OR_RETURN(std::vector<TumListEntry> depth, parse_tum_list(depth_text, depth_txt.c_str()));
  auto by_time = [](const TumListEntry& x, const TumListEntry& y) { return x.timestamp < y.timestamp; };
  std::stable_sort(rgb.begin(), rgb.end(), by_time);
  std::stable_sort(depth.begin(), depth.end(), by_time);
  Eigen::Matrix4d k;
  const std::string k_path = first_existing(root, {"camera-intrinsics.txt", "intrinsics.txt"});
  if (!k_path.empty()) {
    EP_ASSIGN_OR_RETURN(k, read_intrinsics_file(k_path));
  } else if (seq.name.find("freiburg1") != std::string::npos) {
    k = pinhole(517.3, 516.5, 318.6, 255.3);
  } else if (seq.name.find("freiburg2") != std::string::npos) {
    k = pinhole(520.9, 521.0, 325.1, 249.7);
  } else if (seq.name.find("freiburg3") != std::string::npos) {
    k = pinhole(535.4, 539.2, 320.1, 247.6);
  } else {
    k = pinhole(525.0, 525.0, 319.5, 239.5);
    EP_LOG_WARNING("tum:%s: no camera-intrinsics.txt and no freiburgN in the name; using 525/525/319.5/239.5",
                   dir.c_str());
  }
  std::vector<TumPose> trajectory;
  const std::string gt = (root / "groundtruth.txt").string();
  if (path_exists(gt)) {
    EP_ASSIGN_OR_RETURN(std::string gt_text, text::read_text_file(gt));
    EP_ASSIGN_OR_RETURN(trajectory, parse_tum_trajectory(gt_text, gt.c_str()));
  }
  std::vector<double> ta, tb;
  for (auto& e : rgb) ta.push_back(e.timestamp);
  for (auto& e : depth) tb.push_back(e.timestamp);
  for (auto [i, j] : associate_by_time(ta, tb, kTumAssociationMaxDiffS)) {
    RecordedView v;
    v.colour_path = (root / rgb[i].path).string();
    v.depth_path = (root / depth[j].path).string();
    v.cam2img = k;
    v.depth_cam2img = k;
    v.timestamp = rgb[i].timestamp;
    if (!trajectory.empty()) {
      // Ground truth runs at a higher rate; a colour frame further than 0.1 s from a sample gets no pose.
      Expected<Eigen::Matrix4d> pose = interpolate_tum(trajectory, v.timestamp, 1e-6, 0.1);
      if (pose.has_value()) {
        v.cam2global = *pose;
        v.has_pose = true;
      }
    }
    seq.views.push_back(std::move(v));
  }
  if (seq.views.empty())
    return Status::error(StatusCode::kNotFound, "tum:%s: no colour/depth pairs within %.0f ms", dir.c_str(),
                         kTumAssociationMaxDiffS * 1000);
  return seq;
}

// ---------------------------------------------------------------- demo:
Expected<RecordedSequence> describe_demo_dir(const std::string& dir) {
  EP_RETURN_IF_ERROR(require_dir(dir, "demo"));
  const fs::path root(dir);
  RecordedSequence seq;
  seq.kind = "demo";
  seq.name = folder_name(dir);
  seq.depth_shift = 1000.f;
  EP_ASSIGN_OR_RETURN(Eigen::Matrix4d k, read_intrinsics_file((root / "intrinsic.txt").string()));
  const std::string align_path = (root / "axis_align_matrix.txt").string();
  if (path_exists(align_path)) {
    EP_ASSIGN_OR_RETURN(Eigen::Matrix4d a, read_matrix4_file(align_path));
    seq.axis_align = a;
  } else {
    EP_LOG_WARNING("demo:%s: no axis_align_matrix.txt; using identity", dir.c_str());
  }
  const std::string poses_path = (root / "poses.txt").string();
  EP_ASSIGN_OR_RETURN(std::string poses_text, text::read_text_file(poses_path));
  text::LineReader lines(poses_text);
  std::string_view line;
  bool header = true;
  while (lines.next(&line)) {
    if (header) {  // the demo skips its first line unconditionally
      header = false;
      continue;
    }
    if (text::is_blank_or_comment(line)) continue;
    TumPose p;
    std::string_view stamp;
    EP_RETURN_IF_ERROR(parse_tum_line(line, poses_path.c_str(), lines.line_number(), &p, &stamp));
    RecordedView v;
    const std::string s(stamp);
    v.colour_path = (root / "rgb" / (s + ".jpg")).string();
    if (!path_exists(v.colour_path) && path_exists(root / "rgb" / (s + ".png"))) v.colour_path = (root / "rgb" / (s + ".png")).string();
    v.depth_path = (root / "depth" / (s + ".png")).string();
    v.cam2img = k;
    v.depth_cam2img = k;
    v.cam2global = to_camera_pose(tum_to_matrix(p), PoseConvention::kBody);
    v.has_pose = true;
    v.timestamp = p.timestamp;
    seq.views.push_back(std::move(v));
  }
  if (seq.views.empty()) return Status::error(StatusCode::kNotFound, "demo:%s: poses.txt lists no frames", dir.c_str());
  return seq;
}

}  // namespace ep::drivers
