// The reference's four fused levels (dump/sparse_levelL_coords.npy, fused_levelL_feats.npy) as
// device sparse tensors, 32 rows spare each: the input of the parity tests of the detection head
// and the grounding neck.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "embodied/nets/sparse_tensor.h"
#include "embodied/vk/graph.h"

namespace ep::test {

struct FusedLevels {
  std::array<nets::SparseTensor, 4> levels;
  std::array<uint32_t, 4> rows{};
  // Host copies the tensors upload from (kept alive until the graph is built).
  std::vector<std::vector<int32_t>> coords = std::vector<std::vector<int32_t>>(4);
  std::vector<std::vector<float>> feats = std::vector<std::vector<float>>(4);
};

// `dump_dir`: the fixture's dump folder; one count slot per level is taken from `slots`.
void load_fused_levels(const std::string& dump_dir, vk::GraphBuilder& g, nets::CountSlots& slots, FusedLevels* out);

}  // namespace ep::test
