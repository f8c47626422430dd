#include "embodied/vk/spirv_reflect.h"

#include <unordered_map>
#include <vector>

namespace ep::vk {
namespace {

// Opcodes and enums from the SPIR-V specification.
enum : uint32_t {
  kOpTypeBool = 20, kOpTypeInt = 21, kOpTypeFloat = 22, kOpTypeVector = 23, kOpTypeMatrix = 24,
  kOpTypeImage = 25, kOpTypeSampledImage = 27, kOpTypeArray = 28, kOpTypeRuntimeArray = 29, kOpTypeStruct = 30, kOpTypePointer = 32,
  kOpConstant = 43, kOpSpecConstantTrue = 48, kOpSpecConstantFalse = 49, kOpSpecConstant = 50,
  kOpSpecConstantComposite = 51, kOpVariable = 59, kOpDecorate = 71, kOpMemberDecorate = 72,
  kOpExecutionMode = 16, kOpExecutionModeId = 331,
};
enum : uint32_t {
  kDecSpecId = 1, kDecBlock = 2, kDecBufferBlock = 3, kDecArrayStride = 6, kDecBuiltIn = 11,
  kDecBinding = 33, kDecDescriptorSet = 34, kDecOffset = 35,
};
enum : uint32_t { kScUniformConstant = 0, kScUniform = 2, kScPushConstant = 9, kScStorageBuffer = 12 };
enum : uint32_t { kDimBuffer = 5, kImageFormatRgba32f = 1 };
enum : uint32_t { kModeLocalSize = 17, kModeLocalSizeId = 38, kBuiltInWorkgroupSize = 25 };

struct Type {
  uint32_t op = 0;
  uint32_t a = 0, b = 0, c = 0, d = 0;  // meaning depends on op
  std::vector<uint32_t> members;
};

struct Decorations {
  int binding = -1, set = -1, spec_id = -1, array_stride = -1;
  bool block = false, buffer_block = false, workgroup_size = false;
  std::unordered_map<uint32_t, uint32_t> member_offsets;
};

class Reader {
 public:
  explicit Reader(std::span<const uint32_t> w) : w_(w) {}

  Status run(ShaderInterface* out) {
    if (w_.size() < 5) return Status(StatusCode::kCorruptData, "SPIR-V shorter than its header");
    if (w_[0] != 0x07230203u) return Status(StatusCode::kCorruptData, "SPIR-V magic number missing");
    const uint32_t bound = w_[3];
    if (bound == 0 || bound > (1u << 22)) return Status(StatusCode::kCorruptData, "SPIR-V id bound implausible");
    size_t i = 5;
    while (i < w_.size()) {
      const uint32_t count = w_[i] >> 16;
      const uint32_t op = w_[i] & 0xffffu;
      if (count == 0 || i + count > w_.size()) return Status(StatusCode::kCorruptData, "SPIR-V instruction overruns the module");
      EP_RETURN_IF_ERROR(visit(op, w_.subspan(i + 1, count - 1), bound, out));
      i += count;
    }
    return finish(out);
  }

 private:
  Status visit(uint32_t op, std::span<const uint32_t> a, uint32_t bound, ShaderInterface* out) {
    auto need = [&](size_t n) -> Status {
      return a.size() >= n ? Status::ok() : Status(StatusCode::kCorruptData, "SPIR-V instruction too short");
    };
    switch (op) {
      case kOpExecutionMode:
        EP_RETURN_IF_ERROR(need(2));
        if (a[1] == kModeLocalSize) {
          EP_RETURN_IF_ERROR(need(5));
          out->local_size[0] = a[2]; out->local_size[1] = a[3]; out->local_size[2] = a[4];
        }
        break;
      case kOpExecutionModeId:
        EP_RETURN_IF_ERROR(need(2));
        if (a[1] == kModeLocalSizeId) out->local_size_from_spec = true;
        break;
      case kOpDecorate: {
        EP_RETURN_IF_ERROR(need(2));
        Decorations& d = decorations_[a[0]];
        switch (a[1]) {
          case kDecBinding: EP_RETURN_IF_ERROR(need(3)); d.binding = static_cast<int>(a[2]); break;
          case kDecDescriptorSet: EP_RETURN_IF_ERROR(need(3)); d.set = static_cast<int>(a[2]); break;
          case kDecSpecId: EP_RETURN_IF_ERROR(need(3)); d.spec_id = static_cast<int>(a[2]); break;
          case kDecArrayStride: EP_RETURN_IF_ERROR(need(3)); d.array_stride = static_cast<int>(a[2]); break;
          case kDecBlock: d.block = true; break;
          case kDecBufferBlock: d.buffer_block = true; break;
          case kDecBuiltIn: EP_RETURN_IF_ERROR(need(3)); d.workgroup_size = a[2] == kBuiltInWorkgroupSize; break;
          default: break;
        }
        break;
      }
      case kOpMemberDecorate:
        EP_RETURN_IF_ERROR(need(3));
        if (a[2] == kDecOffset) {
          EP_RETURN_IF_ERROR(need(4));
          decorations_[a[0]].member_offsets[a[1]] = a[3];
        }
        break;
      case kOpTypeBool: case kOpTypeInt: case kOpTypeFloat: case kOpTypeVector: case kOpTypeMatrix:
      case kOpTypeArray: case kOpTypeRuntimeArray: case kOpTypeStruct: case kOpTypePointer: {
        EP_RETURN_IF_ERROR(need(1));
        if (a[0] >= bound) return Status(StatusCode::kCorruptData, "SPIR-V id out of bounds");
        Type t;
        t.op = op;
        if (op == kOpTypeStruct) {
          t.members.assign(a.begin() + 1, a.end());
        } else {
          if (a.size() > 1) t.a = a[1];
          if (a.size() > 2) t.b = a[2];
        }
        types_[a[0]] = std::move(t);
        break;
      }
      case kOpTypeImage: {  // id, sampled type, Dim, Depth, Arrayed, MS, Sampled, format
        EP_RETURN_IF_ERROR(need(8));
        if (a[0] >= bound) return Status(StatusCode::kCorruptData, "SPIR-V id out of bounds");
        Type t;
        t.op = op;
        t.a = a[2];
        t.b = a[6];
        t.c = a[1];
        t.d = a[7];
        types_[a[0]] = std::move(t);
        break;
      }
      case kOpTypeSampledImage: {
        EP_RETURN_IF_ERROR(need(2));
        if (a[0] >= bound) return Status(StatusCode::kCorruptData, "SPIR-V id out of bounds");
        Type t;
        t.op = op;
        t.a = a[1];
        types_[a[0]] = std::move(t);
        break;
      }
      case kOpConstant:
        EP_RETURN_IF_ERROR(need(3));
        constants_[a[1]] = a[2];
        break;
      case kOpSpecConstant: case kOpSpecConstantTrue: case kOpSpecConstantFalse:
        EP_RETURN_IF_ERROR(need(2));
        spec_constants_.push_back(a[1]);
        if (op == kOpSpecConstant && a.size() > 2) constants_[a[1]] = a[2];
        break;
      case kOpSpecConstantComposite:
        EP_RETURN_IF_ERROR(need(2));
        composites_.push_back(a[1]);
        break;
      case kOpVariable:
        EP_RETURN_IF_ERROR(need(3));
        variables_.push_back({a[0], a[1], a[2]});
        break;
      default:
        break;
    }
    return Status::ok();
  }

  // Byte size of a type in a push-constant block (std430-like, from the decorated offsets).
  Expected<uint32_t> size_of(uint32_t id, int depth) {
    if (depth > 8) return Status(StatusCode::kCorruptData, "SPIR-V type nesting too deep");
    auto it = types_.find(id);
    if (it == types_.end()) return Status(StatusCode::kCorruptData, "SPIR-V refers to an unknown type");
    const Type& t = it->second;
    switch (t.op) {
      case kOpTypeBool: return 4u;
      case kOpTypeInt: case kOpTypeFloat: return t.a / 8;
      case kOpTypeVector: case kOpTypeMatrix: {
        EP_ASSIGN_OR_RETURN(uint32_t e, size_of(t.a, depth + 1));
        return e * t.b;
      }
      case kOpTypeArray: {
        auto c = constants_.find(t.b);
        if (c == constants_.end()) return Status(StatusCode::kCorruptData, "SPIR-V array length is not a constant");
        uint32_t stride = 0;
        auto d = decorations_.find(id);
        if (d != decorations_.end() && d->second.array_stride > 0) {
          stride = static_cast<uint32_t>(d->second.array_stride);
        } else {
          EP_ASSIGN_OR_RETURN(stride, size_of(t.a, depth + 1));
        }
        return stride * c->second;
      }
      case kOpTypeStruct: {
        uint32_t end = 0;
        auto d = decorations_.find(id);
        for (uint32_t m = 0; m < t.members.size(); ++m) {
          uint32_t off = 0;
          if (d != decorations_.end()) {
            auto o = d->second.member_offsets.find(m);
            if (o != d->second.member_offsets.end()) off = o->second;
          }
          EP_ASSIGN_OR_RETURN(uint32_t sz, size_of(t.members[m], depth + 1));
          if (off + sz > end) end = off + sz;
        }
        return end;
      }
      default:
        return Status(StatusCode::kUnsupported, "SPIR-V push-constant member type not understood");
    }
  }

  Status finish(ShaderInterface* out) {
    for (uint32_t id : spec_constants_) {
      auto d = decorations_.find(id);
      if (d == decorations_.end() || d->second.spec_id < 0) continue;
      if (out->spec_constant_count >= ShaderInterface::kMaxSpecConstants) {
        return Status(StatusCode::kUnsupported, "shader has too many specialization constants");
      }
      out->spec_constant_ids[out->spec_constant_count++] = static_cast<uint32_t>(d->second.spec_id);
    }
    for (uint32_t id : composites_) {
      auto d = decorations_.find(id);
      if (d != decorations_.end() && d->second.workgroup_size) out->local_size_from_spec = true;
    }
    for (const Variable& v : variables_) {
      auto ptr = types_.find(v.type);
      if (ptr == types_.end() || ptr->second.op != kOpTypePointer) {
        return Status(StatusCode::kCorruptData, "SPIR-V variable without a pointer type");
      }
      const uint32_t pointee = ptr->second.b;
      if (v.storage == kScPushConstant) {
        EP_ASSIGN_OR_RETURN(uint32_t sz, size_of(pointee, 0));
        out->push_constant_bytes = sz;
        continue;
      }
      if (v.storage != kScStorageBuffer && v.storage != kScUniform && v.storage != kScUniformConstant) continue;
      auto d = decorations_.find(v.id);
      if (d == decorations_.end() || d->second.binding < 0) {
        return Status(StatusCode::kCorruptData, "SPIR-V buffer variable without a binding");
      }
      if (d->second.set > 0) return Status(StatusCode::kUnsupported, "shader uses a descriptor set other than 0");
      const uint32_t b = static_cast<uint32_t>(d->second.binding);
      if (b >= ShaderInterface::kMaxBindings) return Status(StatusCode::kUnsupported, "shader binding index too high");
      if (v.storage == kScUniformConstant) {
        // samplerBuffer / usamplerBuffer (a sampled image of Dim Buffer, sampled = 1), or an
        // rgba32f imageBuffer (an image of Dim Buffer, sampled = 2).
        auto st = types_.find(pointee);
        if (st != types_.end() && st->second.op == kOpTypeImage && st->second.a == kDimBuffer && st->second.b == 2) {
          if (st->second.d != kImageFormatRgba32f) {
            return Status::error(StatusCode::kUnsupported, "binding %u: only rgba32f storage texel buffers are supported", b);
          }
          if (out->bindings[b] != DescriptorKind::kNone) {
            return Status::error(StatusCode::kCorruptData, "SPIR-V binding %u declared twice", b);
          }
          out->bindings[b] = DescriptorKind::kStorageTexelBuffer;
          if (b + 1 > out->binding_count) out->binding_count = b + 1;
          continue;
        }
        if (st == types_.end() || st->second.op != kOpTypeSampledImage) {
          return Status::error(StatusCode::kUnsupported, "binding %u: only samplerBuffer texel buffers are supported", b);
        }
        auto im = types_.find(st->second.a);
        if (im == types_.end() || im->second.op != kOpTypeImage || im->second.a != kDimBuffer || im->second.b != 1) {
          return Status::error(StatusCode::kUnsupported, "binding %u: only samplerBuffer texel buffers are supported", b);
        }
        auto sampled = types_.find(im->second.c);
        const bool uint_texels = sampled != types_.end() && sampled->second.op == kOpTypeInt;
        if (out->bindings[b] != DescriptorKind::kNone) {
          return Status::error(StatusCode::kCorruptData, "SPIR-V binding %u declared twice", b);
        }
        out->bindings[b] = uint_texels ? DescriptorKind::kUniformTexelBufferUint : DescriptorKind::kUniformTexelBuffer;
        if (b + 1 > out->binding_count) out->binding_count = b + 1;
        continue;
      }
      auto pd = decorations_.find(pointee);
      const bool buffer_block = pd != decorations_.end() && pd->second.buffer_block;
      out->bindings[b] = (v.storage == kScStorageBuffer || buffer_block) ? DescriptorKind::kStorageBuffer
                                                                          : DescriptorKind::kUniformBuffer;
      if (b + 1 > out->binding_count) out->binding_count = b + 1;
    }
    for (uint32_t b = 0; b < out->binding_count; ++b) {
      if (out->bindings[b] == DescriptorKind::kNone) {
        return Status::error(StatusCode::kUnsupported, "shader bindings are not contiguous (binding %u unused)", b);
      }
    }
    return Status::ok();
  }

  struct Variable {
    uint32_t type, id, storage;
  };
  std::span<const uint32_t> w_;
  std::unordered_map<uint32_t, Type> types_;
  std::unordered_map<uint32_t, Decorations> decorations_;
  std::unordered_map<uint32_t, uint32_t> constants_;
  std::vector<uint32_t> spec_constants_;
  std::vector<uint32_t> composites_;
  std::vector<Variable> variables_;
};

}  // namespace

Expected<ShaderInterface> reflect_spirv(std::span<const uint32_t> words) {
  ShaderInterface out;
  Reader r(words);
  EP_RETURN_IF_ERROR(r.run(&out));
  return out;
}

}  // namespace ep::vk
