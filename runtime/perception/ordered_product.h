// A small float32 matrix product with its summation order fixed: every entry is
// a(i,0) b(0,j) + a(i,1) b(1,j) + ... summed left to right, each term rounded before it is added.
// Eigen's own fixed-size products may sum the terms pairwise or in packets instead, which moves
// results by an ulp; the camera projection and the box decode feed the parity tests against the
// PyTorch reference and the bit-equal incremental / full-recompute tests, whose figures rest on
// this order. Written as a sum of outer products (column k of a times row k of b) so the order
// is the code's, not the library's.
#pragma once

#include <Eigen/Core>

namespace ep::perception {

template <typename A, typename B>
typename A::PlainObject ordered_product(const Eigen::MatrixBase<A>& a, const Eigen::MatrixBase<B>& b) {
  typename A::PlainObject p = a.col(0) * b.row(0);
  for (Eigen::Index k = 1; k < a.cols(); ++k) p += a.col(k) * b.row(k);
  return p;
}

}  // namespace ep::perception
