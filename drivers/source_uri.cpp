#include "embodied/drivers/source_uri.h"

#include <cmath>

#include "embodied/drivers/recorded/text_numbers.h"

namespace ep::drivers {

const std::string* SourceUri::param(std::string_view key) const {
  for (const auto& [k, v] : params)
    if (k == key) return &v;
  return nullptr;
}

Status SourceUri::check_keys(std::initializer_list<const char*> allowed) const {
  for (const auto& [k, v] : params) {
    bool ok = false;
    for (const char* a : allowed) ok = ok || k == a;
    if (ok) continue;
    char list[160] = "";
    size_t used = 0;
    for (const char* a : allowed)
      used += size_t(std::snprintf(list + used, used < sizeof list ? sizeof list - used : 0, "%s%s", used ? ", " : "", a));
    return Status::error(StatusCode::kInvalidArgument, "%s: unknown option '%s' for %s: (accepted: %s)", text.c_str(),
                         k.c_str(), scheme.c_str(), allowed.size() ? list : "none");
  }
  return Status::ok();
}

Expected<long long> SourceUri::int_param(std::string_view key, long long fallback, long long lo, long long hi) const {
  const std::string* v = param(key);
  if (!v) return fallback;
  long long x = 0;
  if (!text::parse_int64(*v, &x) || x < lo || x > hi)
    return Status::error(StatusCode::kInvalidArgument, "%s: option %.*s=%s must be an integer in [%lld, %lld]",
                         text.c_str(), int(key.size()), key.data(), v->c_str(), lo, hi);
  return x;
}

Expected<double> SourceUri::double_param(std::string_view key, double fallback) const {
  const std::string* v = param(key);
  if (!v) return fallback;
  double x = 0;
  if (!text::parse_double(*v, &x) || !std::isfinite(x))
    return Status::error(StatusCode::kInvalidArgument, "%s: option %.*s=%s must be a number", text.c_str(),
                         int(key.size()), key.data(), v->c_str());
  return x;
}

Expected<bool> SourceUri::bool_param(std::string_view key, bool fallback) const {
  const std::string* v = param(key);
  if (!v) return fallback;
  if (*v == "1" || *v == "true" || *v == "yes" || *v == "on" || v->empty()) return true;
  if (*v == "0" || *v == "false" || *v == "no" || *v == "off") return false;
  return Status::error(StatusCode::kInvalidArgument, "%s: option %.*s=%s must be 0/1", text.c_str(), int(key.size()),
                       key.data(), v->c_str());
}

Expected<SourceUri> parse_source_uri(std::string_view text) {
  SourceUri u;
  u.text = std::string(text);
  const size_t colon = text.find(':');
  if (colon == std::string_view::npos || colon == 0)
    return Status::error(StatusCode::kInvalidArgument, "source '%.*s': expected scheme:path (e.g. frames:DIR, synthetic:)",
                         int(text.size()), text.data());
  u.scheme = std::string(text.substr(0, colon));
  for (char c : u.scheme)
    if (!((c >= 'a' && c <= 'z') || (c >= '0' && c <= '9')))
      return Status::error(StatusCode::kInvalidArgument, "source '%.*s': scheme must be lower-case letters and digits",
                           int(text.size()), text.data());
  std::string_view rest = text.substr(colon + 1);
  const size_t q = rest.find('?');
  u.path = std::string(rest.substr(0, q));
  if (q != std::string_view::npos) {
    std::string_view query = rest.substr(q + 1);
    while (!query.empty()) {
      const size_t amp = query.find('&');
      std::string_view item = query.substr(0, amp);
      if (!item.empty()) {
        const size_t eq = item.find('=');
        std::string key(item.substr(0, eq));
        if (key.empty())
          return Status::error(StatusCode::kInvalidArgument, "source '%.*s': an option without a name", int(text.size()),
                               text.data());
        if (u.param(key))
          return Status::error(StatusCode::kInvalidArgument, "source '%.*s': option '%s' given twice", int(text.size()),
                               text.data(), key.c_str());
        u.params.emplace_back(std::move(key), eq == std::string_view::npos ? std::string() : std::string(item.substr(eq + 1)));
      }
      if (amp == std::string_view::npos) break;
      query.remove_prefix(amp + 1);
    }
  }
  return u;
}

}  // namespace ep::drivers
