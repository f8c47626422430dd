#include "tools/embodied/bench/stage_samples.h"

#include <algorithm>
#include <cmath>
#include <cstring>

namespace ep::cli {

void StageSamples::reserve(size_t frames) {
  for (auto& v : samples_) v.reserve(frames);
}

size_t StageSamples::index(const char* name) {
  size_t i = 0;
  while (i < count_ && std::strcmp(names_[i], name) != 0) ++i;
  if (i == count_) {
    if (count_ == kMaxStages) return kMaxStages;
    names_[count_++] = name;
  }
  return i;
}

size_t StageSamples::add(const char* name, double ms) {
  const size_t i = index(name);
  if (i < kMaxStages && samples_[i].size() < samples_[i].capacity()) samples_[i].push_back(ms);
  return i;
}

Summary summarise(std::vector<double> v) {
  Summary s;
  s.n = v.size();
  if (v.empty()) return s;
  std::sort(v.begin(), v.end());
  s.median = v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]);
  const size_t rank = static_cast<size_t>(std::ceil(0.95 * double(v.size())));  // nearest rank
  s.p95 = v[std::min(v.size(), std::max<size_t>(rank, 1)) - 1];
  return s;
}

}  // namespace ep::cli
