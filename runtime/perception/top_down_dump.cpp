#include "embodied/perception/top_down_dump.h"

#include <vector>

#include "embodied/io/npy.h"
#include "embodied/perception/dump_files.h"

namespace ep::perception {

Status write_top_down_dump(vk::Graph& g, std::span<const uint32_t> cnt, const nets::TopDown& td, const std::string& name,
                           const std::string& dir) {
  const std::string p = dir + "/" + name + "_level";
  for (int l = 0; l < 4; ++l) {
    const nets::TopDownDump& hd = td.dumps()[l];
    const std::string L = std::to_string(l);
    if (l < 3) {
      const uint32_t nu = cnt[hd.union_count], nup = cnt[hd.up_count];
      EP_ASSIGN_OR_RETURN(auto uc, download_coords(g, hd.up_coords, nup));
      EP_RETURN_IF_ERROR(write_i32(p + L + "_up_coords.npy", {nup, 3}, uc));
      EP_ASSIGN_OR_RETURN(auto uf, download_rows(g, hd.up_feats, nup, hd.up_channels));
      EP_RETURN_IF_ERROR(write_f32(p + L + "_up_feats.npy", {nup, hd.up_channels}, uf));
      EP_ASSIGN_OR_RETURN(auto unc, download_coords(g, hd.union_coords, nu));
      EP_RETURN_IF_ERROR(write_i32(p + L + "_union_coords.npy", {nu, 3}, unc));
      EP_ASSIGN_OR_RETURN(auto unf, download_rows(g, hd.union_feats, nu, hd.union_channels));
      EP_RETURN_IF_ERROR(write_f32(p + L + "_union_feats.npy", {nu, hd.union_channels}, unf));
      std::vector<float> ps(nu);
      EP_RETURN_IF_ERROR(g.download(hd.prune_score, ps.data(), uint64_t(nu) * 4));
      EP_RETURN_IF_ERROR(write_f32(p + L + "_prune_score.npy", {nu}, ps));
      std::vector<uint32_t> keep(nu);
      EP_RETURN_IF_ERROR(g.download(hd.keep, keep.data(), uint64_t(nu) * 4));
      std::vector<uint8_t> k8(keep.begin(), keep.end());
      const uint64_t ks[] = {nu};
      EP_RETURN_IF_ERROR(io::write_npy(p + L + "_keep.npy", io::NpyType::kUint8, ks, k8.data()));
    }
    const uint32_t nr = cnt[hd.rows_count];
    EP_ASSIGN_OR_RETURN(auto hc, download_coords(g, hd.coords, nr));
    EP_RETURN_IF_ERROR(write_i32(p + L + "_coords.npy", {nr, 3}, hc));
    EP_ASSIGN_OR_RETURN(auto of, download_rows(g, hd.out_feats, nr, td.spec().out_channels));
    EP_RETURN_IF_ERROR(write_f32(p + L + "_out_feats.npy", {nr, td.spec().out_channels}, of));
  }
  return Status::ok();
}

}  // namespace ep::perception
