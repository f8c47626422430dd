#include "support/parity.h"

#include <cmath>
#include <cstdio>

namespace ep::test {

std::string Parity::describe() const {
  char buf[200];
  std::snprintf(buf, sizeof(buf), "n=%zu nmse=%.3g max_abs=%.3g (max |ref| %.3g) non-finite=%zu", count, nmse, max_abs,
                max_ref, non_finite);
  return buf;
}

Parity compare(std::span<const float> got, std::span<const float> want) {
  Parity p;
  p.count = got.size();
  if (got.size() != want.size()) {
    p.non_finite = got.size() + want.size();
    return p;
  }
  double err = 0, ref = 0;
  for (size_t i = 0; i < got.size(); ++i) {
    if (!std::isfinite(got[i])) {
      ++p.non_finite;
      continue;
    }
    const double d = static_cast<double>(got[i]) - want[i];
    err += d * d;
    ref += static_cast<double>(want[i]) * want[i];
    p.max_abs = std::max(p.max_abs, std::fabs(d));
    p.max_ref = std::max(p.max_ref, std::fabs(static_cast<double>(want[i])));
  }
  p.nmse = err / std::max(ref, 1e-30);
  return p;
}

::testing::AssertionResult within(const Parity& p, double nmse_tol, double abs_tol) {
  if (p.non_finite == 0 && p.nmse <= nmse_tol && p.max_abs <= abs_tol) return ::testing::AssertionSuccess() << p.describe();
  return ::testing::AssertionFailure() << p.describe() << " (tolerance nmse " << nmse_tol << ", abs " << abs_tol << ")";
}

}  // namespace ep::test
