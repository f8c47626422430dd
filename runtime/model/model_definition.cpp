#include "embodied/model/model_definition.h"

#include <fstream>
#include <nlohmann/json.hpp>

namespace ep::model {

// Hyper-parameters of a model definition (models/<kind>.json, FORMAT.md section 8 keys): the
// `hyper` object with the variant's members on top.
Expected<HyperTable> read_definition_hyper(const std::string& spec, const std::string& kind) {
  std::string path = spec, variant = "official";
  if (const size_t colon = spec.rfind(':'); colon != std::string::npos && spec.find(".json", colon) == std::string::npos) {
    path = spec.substr(0, colon);
    variant = spec.substr(colon + 1);
  }
  nlohmann::json j;
  try {
    std::ifstream in(path);
    if (!in) return Status::error(StatusCode::kNotFound, "cannot read '%s'", path.c_str());
    j = nlohmann::json::parse(in);
    if (j.value("kind", "") != kind) {
      return Status::error(StatusCode::kInvalidArgument, "'%s' is not a %s definition", path.c_str(), kind.c_str());
    }
    if (!j.contains("variants") || !j["variants"].contains(variant)) {
      return Status::error(StatusCode::kNotFound, "'%s' has no variant '%s'", path.c_str(), variant.c_str());
    }
    nlohmann::json h = j["hyper"];
    for (auto& [k, v] : j["variants"][variant].items()) h[k] = v;
    HyperTable t;
    for (auto& [k, v] : h.items()) {
      HyperValue hv;
      hv.key = k;
      if (v.is_number_integer()) {
        hv.type = HyperType::kInt, hv.ints = {v.get<int64_t>()};
      } else if (v.is_number()) {
        hv.type = HyperType::kFloat, hv.floats = {v.get<double>()};
      } else if (v.is_string()) {
        hv.type = HyperType::kString, hv.strings = {v.get<std::string>()};
      } else if (v.is_array() && !v.empty() && v[0].is_string()) {
        hv.type = HyperType::kStringList;
        for (auto& e : v) hv.strings.push_back(e.get<std::string>());
      } else if (v.is_array()) {
        bool all_int = true;
        for (auto& e : v) all_int = all_int && e.is_number_integer();
        hv.type = all_int ? HyperType::kIntList : HyperType::kFloatList;
        for (auto& e : v) all_int ? hv.ints.push_back(e.get<int64_t>()) : hv.floats.push_back(e.get<double>());
      } else {
        continue;
      }
      EP_RETURN_IF_ERROR(t.add(std::move(hv)));
    }
    return t;
  } catch (const std::exception& e) {
    return Status::error(StatusCode::kCorruptData, "'%s': %s", path.c_str(), e.what());
  }
}

}  // namespace ep::model
