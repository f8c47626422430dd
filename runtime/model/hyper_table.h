// The typed key/value table of a model file's hyper-parameters (models/FORMAT.md, "hyper").
// Decoded once when the file is opened; getters return Expected so a missing key or a wrong
// type is a clear error naming the key.
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "embodied/core/status.h"

namespace ep::model {

enum class HyperType : uint8_t { kInt = 1, kFloat = 2, kString = 3, kIntList = 4, kFloatList = 5, kStringList = 6 };
const char* hyper_type_name(HyperType t);

struct HyperValue {
  std::string key;
  HyperType type = HyperType::kInt;
  std::vector<int64_t> ints;         // kInt (one value), kIntList
  std::vector<double> floats;        // kFloat (one value), kFloatList
  std::vector<std::string> strings;  // kString (one value), kStringList
};

class HyperTable {
 public:
  // Decodes `count` entries that must fill `bytes` exactly; every length is bounds-checked.
  static Expected<HyperTable> parse(std::span<const uint8_t> bytes, uint32_t count);

  Status add(HyperValue value);  // rejects a duplicate key
  const HyperValue* find(std::string_view key) const;
  const std::vector<HyperValue>& entries() const { return entries_; }

  Expected<int64_t> get_int(std::string_view key) const;
  Expected<double> get_float(std::string_view key) const;  // an int value is accepted too
  Expected<std::string> get_string(std::string_view key) const;
  Expected<std::vector<int64_t>> get_int_list(std::string_view key) const;
  Expected<std::vector<double>> get_float_list(std::string_view key) const;  // int lists accepted
  Expected<std::vector<std::string>> get_string_list(std::string_view key) const;

  // "value" text for tools: 42, 0.01, "multiview", [3, 4, 6, 3].
  std::string format_value(const HyperValue& v) const;

 private:
  Expected<const HyperValue*> typed(std::string_view key, HyperType a, HyperType b) const;
  std::vector<HyperValue> entries_;
};

}  // namespace ep::model
