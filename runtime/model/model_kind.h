// Kinds of model file and storage types of their tensors (models/FORMAT.md).
#pragma once

#include <cstddef>
#include <cstdint>

namespace ep::model {

enum class ModelKind : uint32_t { kDetection = 1, kOccupancy = 2, kGrounding = 3 };
const char* model_kind_name(ModelKind kind);  // "detection", "occupancy", "grounding"
bool is_known_kind(uint32_t value);

enum class DType : uint8_t { kFloat32 = 1, kFloat16 = 2 };
const char* dtype_name(DType t);  // "fp32", "fp16"
size_t dtype_size(DType t);
bool is_known_dtype(uint8_t value);

}  // namespace ep::model
