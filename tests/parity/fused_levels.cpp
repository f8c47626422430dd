#include "fused_levels.h"

#include "npy_rows.h"
#include "embodied/ops/voxel_hash.h"

namespace ep::test {

void load_fused_levels(const std::string& dump_dir, vk::GraphBuilder& g, nets::CountSlots& slots, FusedLevels* out) {
  for (int l = 0; l < 4; ++l) {
    std::vector<uint64_t> s;
    auto c = load_i32(dump_dir + "/sparse_level" + std::to_string(l) + "_coords.npy", &s);
    NpyF32 f = load_f32(dump_dir + "/fused_level" + std::to_string(l) + "_feats.npy");
    out->rows[l] = static_cast<uint32_t>(s[0]);
    const uint32_t cap = out->rows[l] + 32, ch = static_cast<uint32_t>(f.shape[1]);
    out->coords[l] = coords4(c, out->rows[l], cap);
    out->feats[l] = pad_rows(f.data, out->rows[l], ch, cap);
    nets::SparseTensor& t = out->levels[l];
    t.channels = ch;
    t.capacity = cap;
    t.stride = 8 << l;
    t.count_index = slots.take();
    t.coords = g.tensor("fused coords", out->coords[l].size() * 4, vk::MemoryCategory::kState, out->coords[l].data());
    t.feats = g.tensor("fused feats", out->feats[l].size() * 4, vk::MemoryCategory::kState, out->feats[l].data());
    t.table = nets::make_voxel_table(g, "fused", ops::voxel_table_slots(cap, cap), vk::MemoryCategory::kState);
  }
}

}  // namespace ep::test
