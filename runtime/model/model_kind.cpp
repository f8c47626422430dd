#include "embodied/model/model_kind.h"

namespace ep::model {

const char* model_kind_name(ModelKind kind) {
  switch (kind) {
    case ModelKind::kDetection: return "detection";
    case ModelKind::kOccupancy: return "occupancy";
    case ModelKind::kGrounding: return "grounding";
  }
  return "unknown";
}

bool is_known_kind(uint32_t value) { return value >= 1 && value <= 3; }

const char* dtype_name(DType t) { return t == DType::kFloat16 ? "fp16" : "fp32"; }
size_t dtype_size(DType t) { return t == DType::kFloat16 ? 2 : 4; }
bool is_known_dtype(uint8_t value) { return value == 1 || value == 2; }

}  // namespace ep::model
