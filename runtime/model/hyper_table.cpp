#include "embodied/model/hyper_table.h"

#include <cinttypes>
#include <cstdio>

#include "embodied/model/byte_reader.h"
#include "embodied/model/utf8.h"

namespace ep::model {
namespace {

// Bounds of one entry: generous for any real network, small enough that a hostile count cannot
// make the loader allocate much.
constexpr uint32_t kMaxKeyBytes = 128;
constexpr uint32_t kMaxListCount = 4096;
constexpr uint32_t kMaxStringBytes = 4096;

Status corrupt_entry(uint32_t index, size_t offset, const char* what) {
  return Status::error(StatusCode::kCorruptData, "hyper-parameter entry %u (section offset %zu): %s", index, offset,
                       what);
}

bool is_key(std::string_view s) {
  if (s.empty()) return false;
  for (char c : s) {
    if (!((c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '.' || c == '_')) return false;
  }
  return true;
}

}  // namespace

const char* hyper_type_name(HyperType t) {
  switch (t) {
    case HyperType::kInt: return "int";
    case HyperType::kFloat: return "float";
    case HyperType::kString: return "string";
    case HyperType::kIntList: return "int list";
    case HyperType::kFloatList: return "float list";
    case HyperType::kStringList: return "string list";
  }
  return "?";
}

Expected<HyperTable> HyperTable::parse(std::span<const uint8_t> bytes, uint32_t count) {
  HyperTable table;
  ByteReader r(bytes);
  for (uint32_t i = 0; i < count; ++i) {
    const size_t at = r.position();
    uint16_t key_bytes = 0;
    uint8_t type = 0, reserved = 0;
    uint32_t n = 0;
    if (!r.read(&key_bytes) || !r.read(&type) || !r.read(&reserved) || !r.read(&n)) {
      return corrupt_entry(i, at, "entry header runs past the section");
    }
    std::string_view key;
    if (key_bytes == 0 || key_bytes > kMaxKeyBytes || !r.read_text(key_bytes, &key) || !is_key(key)) {
      return corrupt_entry(i, at, "key missing, too long or not [a-z0-9._]");
    }
    if (reserved != 0) return corrupt_entry(i, at, "reserved byte is not 0");
    HyperValue v;
    v.key = std::string(key);
    if (type < 1 || type > 6) return corrupt_entry(i, at, "unknown value type");
    v.type = static_cast<HyperType>(type);
    const bool scalar = v.type == HyperType::kInt || v.type == HyperType::kFloat;
    if (scalar && n != 1) return corrupt_entry(i, at, "a scalar must have count 1");
    if (!scalar && n > (v.type == HyperType::kString ? kMaxStringBytes : kMaxListCount)) {
      return corrupt_entry(i, at, "count too large");
    }
    switch (v.type) {
      case HyperType::kInt:
      case HyperType::kIntList:
        for (uint32_t k = 0; k < n; ++k) {
          int64_t x;
          if (!r.read(&x)) return corrupt_entry(i, at, "values run past the section");
          v.ints.push_back(x);
        }
        break;
      case HyperType::kFloat:
      case HyperType::kFloatList:
        for (uint32_t k = 0; k < n; ++k) {
          double x;
          if (!r.read(&x)) return corrupt_entry(i, at, "values run past the section");
          v.floats.push_back(x);
        }
        break;
      case HyperType::kString: {
        std::string_view s;
        if (!r.read_text(n, &s)) return corrupt_entry(i, at, "string runs past the section");
        if (!is_clean_utf8(s)) return corrupt_entry(i, at, "string is not clean UTF-8");
        v.strings.emplace_back(s);
        break;
      }
      case HyperType::kStringList:
        for (uint32_t k = 0; k < n; ++k) {
          uint32_t len = 0;
          std::string_view s;
          if (!r.read(&len) || len > kMaxStringBytes || !r.read_text(len, &s)) {
            return corrupt_entry(i, at, "list string runs past the section or is too long");
          }
          if (!is_clean_utf8(s)) return corrupt_entry(i, at, "list string is not clean UTF-8");
          v.strings.emplace_back(s);
        }
        break;
    }
    Status st = table.add(std::move(v));
    if (!st) return st;
  }
  if (r.remaining() != 0) {
    return Status::error(StatusCode::kCorruptData, "hyper-parameter section has %zu bytes after its %u entries",
                         r.remaining(), count);
  }
  return table;
}

Status HyperTable::add(HyperValue value) {
  if (find(value.key)) {
    return Status::error(StatusCode::kCorruptData, "hyper-parameter '%s' appears twice", value.key.c_str());
  }
  entries_.push_back(std::move(value));
  return Status::ok();
}

const HyperValue* HyperTable::find(std::string_view key) const {
  for (const HyperValue& v : entries_) {
    if (v.key == key) return &v;
  }
  return nullptr;
}

Expected<const HyperValue*> HyperTable::typed(std::string_view key, HyperType a, HyperType b) const {
  const HyperValue* v = find(key);
  if (!v) {
    return Status::error(StatusCode::kNotFound, "hyper-parameter '%.*s' is missing", int(key.size()), key.data());
  }
  if (v->type != a && v->type != b) {
    return Status::error(StatusCode::kInvalidArgument, "hyper-parameter '%.*s' has type %s, expected %s",
                         int(key.size()), key.data(), hyper_type_name(v->type), hyper_type_name(a));
  }
  return v;
}

Expected<int64_t> HyperTable::get_int(std::string_view key) const {
  EP_ASSIGN_OR_RETURN(const HyperValue* v, typed(key, HyperType::kInt, HyperType::kInt));
  return v->ints[0];
}

Expected<double> HyperTable::get_float(std::string_view key) const {
  EP_ASSIGN_OR_RETURN(const HyperValue* v, typed(key, HyperType::kFloat, HyperType::kInt));
  return v->type == HyperType::kFloat ? v->floats[0] : static_cast<double>(v->ints[0]);
}

Expected<std::string> HyperTable::get_string(std::string_view key) const {
  EP_ASSIGN_OR_RETURN(const HyperValue* v, typed(key, HyperType::kString, HyperType::kString));
  return v->strings[0];
}

Expected<std::vector<int64_t>> HyperTable::get_int_list(std::string_view key) const {
  EP_ASSIGN_OR_RETURN(const HyperValue* v, typed(key, HyperType::kIntList, HyperType::kIntList));
  return v->ints;
}

Expected<std::vector<double>> HyperTable::get_float_list(std::string_view key) const {
  EP_ASSIGN_OR_RETURN(const HyperValue* v, typed(key, HyperType::kFloatList, HyperType::kIntList));
  if (v->type == HyperType::kFloatList) return v->floats;
  return std::vector<double>(v->ints.begin(), v->ints.end());
}

Expected<std::vector<std::string>> HyperTable::get_string_list(std::string_view key) const {
  EP_ASSIGN_OR_RETURN(const HyperValue* v, typed(key, HyperType::kStringList, HyperType::kStringList));
  return v->strings;
}

std::string HyperTable::format_value(const HyperValue& v) const {
  char buf[64];
  auto num = [&](double d) {
    std::snprintf(buf, sizeof(buf), "%.9g", d);
    return std::string(buf);
  };
  auto integer = [&](int64_t x) {
    std::snprintf(buf, sizeof(buf), "%" PRId64, x);
    return std::string(buf);
  };
  std::string out;
  switch (v.type) {
    case HyperType::kInt: return integer(v.ints[0]);
    case HyperType::kFloat: return num(v.floats[0]);
    case HyperType::kString: return "\"" + v.strings[0] + "\"";
    case HyperType::kIntList:
      for (size_t i = 0; i < v.ints.size(); ++i) out += (i ? ", " : "") + integer(v.ints[i]);
      return "[" + out + "]";
    case HyperType::kFloatList:
      for (size_t i = 0; i < v.floats.size(); ++i) out += (i ? ", " : "") + num(v.floats[i]);
      return "[" + out + "]";
    case HyperType::kStringList:
      for (size_t i = 0; i < v.strings.size(); ++i) out += (i ? ", \"" : "\"") + v.strings[i] + "\"";
      return "[" + out + "]";
  }
  return out;
}

}  // namespace ep::model
