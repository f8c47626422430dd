// Comparison of a shader's output with its CPU reference: normalised MSE, max abs error, and
// NaN/Inf counts. Each op test states its tolerance next to the call.
#pragma once

#include <gtest/gtest.h>

#include <cstddef>
#include <span>
#include <string>

namespace ep::test {

struct Parity {
  double nmse = 0;       // sum (got - want)^2 / max(sum want^2, tiny)
  double max_abs = 0;    // max |got - want|
  double max_ref = 0;    // max |want|, for scale
  size_t non_finite = 0; // NaN or Inf in got
  size_t count = 0;
  std::string describe() const;
};

Parity compare(std::span<const float> got, std::span<const float> want);

// NaN/Inf-free, nmse <= nmse_tol and max_abs <= abs_tol.
::testing::AssertionResult within(const Parity& p, double nmse_tol, double abs_tol);

}  // namespace ep::test

#define EXPECT_PARITY(got, want, nmse_tol, abs_tol) \
  EXPECT_TRUE(::ep::test::within(::ep::test::compare(got, want), nmse_tol, abs_tol))
