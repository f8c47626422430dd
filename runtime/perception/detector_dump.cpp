// Detector::write_dump: the last answer's intermediate tensors under the names of
// docs/dump-names.md, so they compare file by file with the PyTorch reference's. A debugging
// path (it allocates); the tensors were copied out of the activation arena when the detector
// was created with DetectorOptions::dump.
#include <filesystem>
#include <string>
#include <vector>

#include "io/npy.h"
#include "perception/detector_impl.h"

namespace ep::perception {
namespace {

Status write_f32(const std::string& path, std::vector<uint64_t> shape, const std::vector<float>& v) {
  return io::write_npy(path, io::NpyType::kFloat32, shape, v.data());
}
Status write_i32(const std::string& path, std::vector<uint64_t> shape, const std::vector<int32_t>& v) {
  return io::write_npy(path, io::NpyType::kInt32, shape, v.data());
}

Expected<std::vector<int32_t>> coords(vk::Graph& g, vk::TensorId t, uint32_t rows) {
  std::vector<int32_t> c4(size_t(rows) * 4), c3(size_t(rows) * 3);
  EP_RETURN_IF_ERROR(g.download(t, c4.data(), c4.size() * 4));
  for (uint32_t r = 0; r < rows; ++r)
    for (int a = 0; a < 3; ++a) c3[r * 3 + a] = c4[r * 4 + a];
  return c3;
}

Expected<std::vector<float>> rows_of(vk::Graph& g, vk::TensorId t, uint32_t rows, uint32_t channels) {
  const uint32_t c4 = (channels + 3) / 4;
  std::vector<float> p(size_t(rows) * c4 * 4), out(size_t(rows) * channels);
  EP_RETURN_IF_ERROR(g.download(t, p.data(), p.size() * 4));
  for (uint32_t r = 0; r < rows; ++r)
    for (uint32_t c = 0; c < channels; ++c) out[size_t(r) * channels + c] = p[size_t(r) * c4 * 4 + c];
  return out;
}

}  // namespace

Status Detector::write_dump(const std::string& dir) const {
  const Impl& d = *impl_;
  if (!d.opt.dump) return Status(StatusCode::kFailedPrecondition, "the detector was created without dumps");
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) return Status::error(StatusCode::kIoError, "cannot create '%s'", dir.c_str());
  vk::Graph& g = *d.graph;
  const std::span<const uint32_t> cnt = d.counts_host;
  const std::string p = dir + "/";
  // Input voxels.
  const uint32_t n0 = cnt[d.l0.count_index];
  EP_ASSIGN_OR_RETURN(auto ic, coords(g, d.l0.coords.tensor, n0));
  EP_RETURN_IF_ERROR(write_i32(p + "input_coords.npy", {n0, 3}, ic));
  EP_ASSIGN_OR_RETURN(auto ifs, rows_of(g, d.l0.feats.tensor, n0, 3));
  EP_RETURN_IF_ERROR(write_f32(p + "input_feats.npy", {n0, 3}, ifs));
  // Sparse levels and fusion.
  for (int l = 0; l < 4; ++l) {
    const FusionLevel& f = d.fusion[l];
    const nets::SparseTensor& sp = d.mink->outputs()[l];
    const uint32_t n = cnt[sp.count_index];
    const std::string L = std::to_string(l);
    EP_ASSIGN_OR_RETURN(auto c, coords(g, f.dump_coords, n));
    EP_RETURN_IF_ERROR(write_i32(p + "sparse_level" + L + "_coords.npy", {n, 3}, c));
    EP_ASSIGN_OR_RETURN(auto s, rows_of(g, f.dump_sparse, n, sp.channels));
    EP_RETURN_IF_ERROR(write_f32(p + "sparse_level" + L + "_feats.npy", {n, sp.channels}, s));
    EP_ASSIGN_OR_RETURN(auto sums, rows_of(g, f.sums, n, f.level.channels));
    std::vector<uint32_t> views(n);
    EP_RETURN_IF_ERROR(g.download(f.views, views.data(), uint64_t(n) * 4));
    std::vector<int32_t> count(n);
    for (uint32_t r = 0; r < n; ++r) {
      count[r] = int32_t(views[r]);
      for (uint32_t c2 = 0; c2 < f.level.channels; ++c2) {
        float& v = sums[size_t(r) * f.level.channels + c2];
        v = views[r] ? v / float(views[r]) : 0.f;
      }
    }
    EP_RETURN_IF_ERROR(write_f32(p + "image_level" + L + "_feats.npy", {n, f.level.channels}, sums));
    EP_RETURN_IF_ERROR(write_i32(p + "image_level" + L + "_count.npy", {n}, count));
    const uint32_t fc = ((sp.channels + 3) / 4) * 4 + f.level.channels;
    EP_ASSIGN_OR_RETURN(auto fused, rows_of(g, f.dump_fused, n, fc));
    EP_RETURN_IF_ERROR(write_f32(p + "fused_level" + L + "_feats.npy", {n, fc}, fused));
  }
  // Head.
  const uint32_t P = nets::pred_row_floats(d.classes);
  for (int l = 0; l < 4; ++l) {
    const nets::HeadLevelDump& hd = d.head->dumps()[l];
    const std::string L = std::to_string(l);
    if (l < 3) {
      const uint32_t nu = cnt[hd.union_count], nup = cnt[hd.up_count];
      EP_ASSIGN_OR_RETURN(auto uc, coords(g, hd.up_coords, nup));
      EP_RETURN_IF_ERROR(write_i32(p + "head_level" + L + "_up_coords.npy", {nup, 3}, uc));
      EP_ASSIGN_OR_RETURN(auto uf, rows_of(g, hd.up_feats, nup, hd.up_channels));
      EP_RETURN_IF_ERROR(write_f32(p + "head_level" + L + "_up_feats.npy", {nup, hd.up_channels}, uf));
      EP_ASSIGN_OR_RETURN(auto unc, coords(g, hd.union_coords, nu));
      EP_RETURN_IF_ERROR(write_i32(p + "head_level" + L + "_union_coords.npy", {nu, 3}, unc));
      EP_ASSIGN_OR_RETURN(auto unf, rows_of(g, hd.union_feats, nu, hd.union_channels));
      EP_RETURN_IF_ERROR(write_f32(p + "head_level" + L + "_union_feats.npy", {nu, hd.union_channels}, unf));
      std::vector<float> ps(nu);
      EP_RETURN_IF_ERROR(g.download(hd.prune_score, ps.data(), uint64_t(nu) * 4));
      EP_RETURN_IF_ERROR(write_f32(p + "head_level" + L + "_prune_score.npy", {nu}, ps));
      std::vector<uint32_t> keep(nu);
      EP_RETURN_IF_ERROR(g.download(hd.keep, keep.data(), uint64_t(nu) * 4));
      std::vector<uint8_t> k8(keep.begin(), keep.end());
      const uint64_t ks[] = {nu};
      EP_RETURN_IF_ERROR(io::write_npy(p + "head_level" + L + "_keep.npy", io::NpyType::kUint8, ks, k8.data()));
    }
    const uint32_t nr = cnt[hd.rows_count];
    EP_ASSIGN_OR_RETURN(auto hc, coords(g, hd.coords, nr));
    EP_RETURN_IF_ERROR(write_i32(p + "head_level" + L + "_coords.npy", {nr, 3}, hc));
    EP_ASSIGN_OR_RETURN(auto of, rows_of(g, hd.out_feats, nr, d.head->spec().out_channels));
    EP_RETURN_IF_ERROR(write_f32(p + "head_level" + L + "_out_feats.npy", {nr, d.head->spec().out_channels}, of));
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
