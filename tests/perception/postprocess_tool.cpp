// Command-line front end of the host post-processing for the numpy cross-check
// (check_postprocess.py):
//   ep_postprocess_tool decode ANCHORS.npy BBOX_PRED.npy OUT.npy
//   ep_postprocess_tool nms BOXES.npy SCORES.npy OUT_DIR [--max N] [--keep-pitch-roll] [--pair-slots P]
// decode: [N,3] and [N,12] float32 in, [N,9] float32 out. nms: [M,9] and [M,C] float32 in;
// OUT_DIR/{boxes,labels,scores,candidates,summary}.npy out.
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "embodied/io/npy.h"
#include "embodied/perception/box_decode.h"
#include "embodied/perception/rotated_nms.h"

namespace {

using namespace ep;

int fail(const Status& s) {
  std::fprintf(stderr, "ep_postprocess_tool: %s\n", s.message());
  return 1;
}

int decode(const char* anchors_path, const char* pred_path, const char* out_path) {
  size_t n = 0, n_pred = 0;
  auto anchors = io::read_npy_matrix_f32(anchors_path, 3, &n);
  if (!anchors) return fail(anchors.status());
  auto pred = io::read_npy_matrix_f32(pred_path, perception::kBboxPredDims, &n_pred);
  if (!pred) return fail(pred.status());
  std::vector<float> boxes(n * perception::kBoxDims);
  if (Status s = perception::decode_boxes(*anchors, *pred, boxes); !s) return fail(s);
  const uint64_t shape[2] = {n, perception::kBoxDims};
  if (Status s = io::write_npy(out_path, io::NpyType::kFloat32, shape, boxes.data()); !s) return fail(s);
  return 0;
}

int nms(int argc, char** argv) {
  const std::string out_dir = argv[4];
  perception::NmsOptions options;
  uint64_t pair_slots = UINT64_MAX;
  for (int i = 5; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--max") && i + 1 < argc) {
      options.max_output_boxes = uint32_t(std::strtoul(argv[++i], nullptr, 10));
    } else if (!std::strcmp(argv[i], "--keep-pitch-roll")) {
      options.keep_pitch_roll = true;
    } else if (!std::strcmp(argv[i], "--pair-slots") && i + 1 < argc) {
      pair_slots = std::strtoull(argv[++i], nullptr, 10);
    } else {
      std::fprintf(stderr, "ep_postprocess_tool: unknown option %s\n", argv[i]);
      return 2;
    }
  }
  size_t m = 0, m_scores = 0;
  auto boxes = io::read_npy_matrix_f32(argv[2], perception::kBoxDims, &m);
  if (!boxes) return fail(boxes.status());
  auto scores = io::read_npy_matrix_f32(argv[3], 0, &m_scores);
  if (!scores) return fail(scores.status());
  const uint32_t classes = m_scores ? uint32_t(scores->size() / m_scores) : 0;
  perception::NmsCapacity capacity = perception::nms_worst_case_capacity(uint32_t(m), classes);
  if (pair_slots < capacity.max_overlap_pairs) capacity.max_overlap_pairs = pair_slots;
  std::vector<std::byte> workspace(perception::rotated_nms_workspace_bytes(capacity));
  const size_t cap = m * classes;
  std::vector<float> out_boxes(cap * perception::kBoxDims), out_scores(cap);
  std::vector<uint32_t> labels(cap), rows(cap);
  auto r = perception::rotated_nms({*boxes, *scores, classes}, options, {capacity, workspace},
                                   {out_boxes, labels, out_scores, rows});
  if (!r) return fail(r.status());
  const uint64_t k = r->boxes;
  const uint64_t box_shape[2] = {k, perception::kBoxDims};
  const uint64_t k_shape[1] = {k};
  const int64_t summary[5] = {r->boxes, r->dropped, r->active_candidates, int64_t(r->overlap_pairs),
                              r->pair_capacity_exceeded};
  const uint64_t summary_shape[1] = {5};
  for (Status s : {io::write_npy(out_dir + "/boxes.npy", io::NpyType::kFloat32, box_shape, out_boxes.data()),
                   io::write_npy(out_dir + "/labels.npy", io::NpyType::kInt32, k_shape, labels.data()),
                   io::write_npy(out_dir + "/scores.npy", io::NpyType::kFloat32, k_shape, out_scores.data()),
                   io::write_npy(out_dir + "/candidates.npy", io::NpyType::kInt32, k_shape, rows.data()),
                   io::write_npy(out_dir + "/summary.npy", io::NpyType::kInt64, summary_shape, summary)}) {
    if (!s) return fail(s);
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc == 5 && !std::strcmp(argv[1], "decode")) return decode(argv[2], argv[3], argv[4]);
  if (argc >= 5 && !std::strcmp(argv[1], "nms")) return nms(argc, argv);
  std::fprintf(stderr,
               "usage: ep_postprocess_tool decode ANCHORS.npy BBOX_PRED.npy OUT.npy\n"
               "       ep_postprocess_tool nms BOXES.npy SCORES.npy OUT_DIR [--max N] "
               "[--keep-pitch-roll] [--pair-slots P]\n");
  return 2;
}
