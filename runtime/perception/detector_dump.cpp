// Detector::write_dump: the last answer's intermediate tensors under the names of
// docs/dump-names.md, so they compare file by file with the PyTorch reference's. A debugging
// path (it allocates); the tensors were copied out of the activation arena when the detector
// was created with DetectorOptions::dump.
#include <filesystem>
#include <string>
#include <vector>

#include "embodied/perception/detector_impl.h"
#include "embodied/perception/dump_files.h"
#include "embodied/perception/top_down_dump.h"

namespace ep::perception {

Status Detector::write_dump(const std::string& dir) const {
  const Impl& d = *impl_;
  if (!d.opt.dump) return Status(StatusCode::kFailedPrecondition, "the detector was created without dumps");
  EP_RETURN_IF_ERROR(d.scene.write_dump(dir));
  vk::Graph& g = *d.graph;
  const std::span<const uint32_t> cnt = d.scene.counts_host();
  const std::string p = dir + "/";
  // Head: the top-down tensors, then the predictions.
  EP_RETURN_IF_ERROR(write_top_down_dump(g, cnt, d.head->top_down(), "head", dir));
  const uint32_t P = nets::pred_row_floats(d.classes);
  for (int l = 0; l < 4; ++l) {
    const nets::HeadLevelDump& hd = d.head->dumps()[l];
    const std::string L = std::to_string(l);
    const uint32_t nr = cnt[hd.rows_count];
    std::vector<float> pred(size_t(nr) * P);
    EP_RETURN_IF_ERROR(g.download(hd.pred, pred.data(), pred.size() * 4));
    std::vector<float> center(nr), reg(size_t(nr) * 12), cls(size_t(nr) * d.classes);
    for (uint32_t r = 0; r < nr; ++r) {
      center[r] = pred[size_t(r) * P + nets::kPredCenter];
      for (int k = 0; k < 12; ++k) reg[size_t(r) * 12 + k] = pred[size_t(r) * P + nets::kPredReg + k];
      for (uint32_t c = 0; c < d.classes; ++c) cls[size_t(r) * d.classes + c] = pred[size_t(r) * P + nets::kPredCls + c];
    }
    EP_RETURN_IF_ERROR(write_f32(p + "head_level" + L + "_center.npy", {nr, 1}, center));
    EP_RETURN_IF_ERROR(write_f32(p + "head_level" + L + "_reg.npy", {nr, 12}, reg));
    EP_RETURN_IF_ERROR(write_f32(p + "head_level" + L + "_cls.npy", {nr, d.classes}, cls));
  }
  // Candidates and the answer.
  const uint32_t m = d.candidates;
  EP_RETURN_IF_ERROR(write_f32(p + "prenms_boxes.npy", {m, 9}, std::vector<float>(d.cand_boxes.begin(), d.cand_boxes.begin() + size_t(m) * 9)));
  EP_RETURN_IF_ERROR(write_f32(p + "prenms_scores.npy", {m, d.classes},
                               std::vector<float>(d.cand_scores.begin(), d.cand_scores.begin() + size_t(m) * d.classes)));
  EP_RETURN_IF_ERROR(write_i32(p + "prenms_level.npy", {m}, std::vector<int32_t>(d.cand_level.begin(), d.cand_level.begin() + m)));
  EP_RETURN_IF_ERROR(write_i32(p + "prenms_row.npy", {m}, std::vector<int32_t>(d.cand_row.begin(), d.cand_row.begin() + m)));
  const uint32_t k = static_cast<uint32_t>(d.answer.boxes.size());
  std::vector<float> b(size_t(k) * 9), s(k);
  std::vector<int32_t> lab(k);
  for (uint32_t i = 0; i < k; ++i) {
    std::copy(d.answer.boxes[i].box.begin(), d.answer.boxes[i].box.end(), b.begin() + size_t(i) * 9);
    s[i] = d.answer.boxes[i].score;
    lab[i] = int32_t(d.answer.boxes[i].label);
  }
  EP_RETURN_IF_ERROR(write_f32(p + "boxes.npy", {k, 9}, b));
  EP_RETURN_IF_ERROR(write_f32(p + "scores.npy", {k}, s));
  EP_RETURN_IF_ERROR(write_i32(p + "labels.npy", {k}, lab));
  return Status::ok();
}

}  // namespace ep::perception
