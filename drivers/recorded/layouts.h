// On-disk layouts of recorded RGB-D sequences, each turned into a RecordedSequence at open.
//
//   frames:DIR   7-Scenes / 3DMatch: frame-XXXXXX.color.{jpg,png}, frame-XXXXXX.depth.png (mm;
//                65535 = invalid), frame-XXXXXX.pose.txt (4x4 camera-to-world), camera-intrinsics.txt
//                (3x3, space or tab separated), flat in DIR or in seq-XX/ sub-folders; optional
//                gravity-direction.txt (raw-world gravity, pointing down).
//   scannet:DIR  ScanNet SensReader export: color/N.jpg, depth/N.png (mm), pose/N.txt (4x4),
//                intrinsic/intrinsic_color.txt and intrinsic_depth.txt (4x4); optional
//                axis_align_matrix.txt or a ScanNet <scene>.txt with "axisAlignment = ...".
//   tum:DIR      TUM RGB-D: rgb.txt and depth.txt ("timestamp path"), optional groundtruth.txt
//                (TUM trajectory, interpolated to the colour timestamps); depth scale 5000; colour
//                and depth associated by nearest timestamp within 20 ms. Intrinsics from
//                camera-intrinsics.txt when present, else TUM's published values for
//                freiburg1/2/3 named in the folder, else 525/525/319.5/239.5.
//   demo:DIR     EmbodiedScan demo: poses.txt (header line, then "timestamp x y z qx qy qz qw" of a
//                body x-forward/y-left/z-up frame), rgb/<timestamp>.jpg, depth/<timestamp>.png (mm),
//                intrinsic.txt (4x4; 3x3 accepted), axis_align_matrix.txt.
#pragma once

#include <string>

#include "embodied/drivers/recorded/recorded_sequence.h"

namespace ep::drivers {

inline constexpr double kRecordedFrameRateHz = 30.0;   // timestamps of index-only layouts
inline constexpr double kTumAssociationMaxDiffS = 0.02;
inline constexpr float kTumDepthShift = 5000.f;
inline constexpr uint16_t kSevenScenesInvalidDepth = 65535;

Expected<RecordedSequence> describe_frames_dir(const std::string& dir);
Expected<RecordedSequence> describe_scannet_dir(const std::string& dir);
Expected<RecordedSequence> describe_tum_dir(const std::string& dir);
Expected<RecordedSequence> describe_demo_dir(const std::string& dir);

// TUM "timestamp path" list files (rgb.txt, depth.txt).
struct TumListEntry {
  double timestamp = 0;
  std::string path;
};
Expected<std::vector<TumListEntry>> parse_tum_list(std::string_view text, const char* what);

// Nearest-timestamp association as the TUM tools do it: candidate pairs within max_diff, taken
// greedily from the closest, each entry used once; result sorted by the first list's time.
std::vector<std::pair<size_t, size_t>> associate_by_time(const std::vector<double>& a, const std::vector<double>& b,
                                                         double max_diff);

}  // namespace ep::drivers
