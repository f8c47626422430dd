// What a model file of each kind must hold, derived from its hyper-parameters: the required
// hyper-parameter keys and types, and the exact list of tensors (name and shape) that the
// network reads. Mirrors tools/model_defs.py (file_tensors); models/FORMAT.md lists both.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "embodied/core/status.h"
#include "embodied/model/hyper_table.h"
#include "embodied/model/model_kind.h"

namespace ep::model {

struct TensorSpec {
  std::string name;
  std::vector<uint64_t> shape;
};

// Checks that every hyper-parameter the kind needs is present, typed and in range, and that
// the widths are consistent with each other (fused widths, head divisibility).
Status check_hyper(ModelKind kind, const HyperTable& hyper);

// The tensors in file order. Fails (naming the key) when check_hyper would.
Expected<std::vector<TensorSpec>> expected_tensors(ModelKind kind, const HyperTable& hyper);

}  // namespace ep::model
