// Products of 3-vectors in the order numpy evaluates them on this machine kind, so that the compiled step
// reproduces the Python reference's rounding (its torques are sensitive to theta'_{k+1} at ~1e5 N m s/rad,
// so one ulp matters at the 1e-9 N m the tests demand). numpy's matmul and dot go to its bundled OpenBLAS,
// whose kernels use fused multiply-adds; measured on the x86-64 (Haswell kernel) machines of this project:
//   1-D dot and a (1, 3) matrix times x:  fma(a2, x2, fma(a1, x1, a0 x0))
//   an (r >= 2, 3) matrix times x:        fma(a2, x2, fma(a0, x0, a1 x1))  per row
// Other shapes use Eigen's products (agreement then is to rounding of a different order, ~1e-10 N m).
// On another BLAS kernel the orders differ and the agreement falls back to that level; nothing else changes.
#pragma once

#include <cmath>

#include "types.hpp"

namespace fjk {

template <typename VecA, typename VecB>
inline double dot_like_numpy(const VecA& a, const VecB& b) {
  if (a.size() == 3) return std::fma(a[2], b[2], std::fma(a[1], b[1], a[0] * b[0]));
  return a.dot(b);
}

/// y = A x (y must not alias x).
template <typename MatA, typename VecX, typename VecY>
inline void matvec_like_numpy(const MatA& A, const VecX& x, VecY& y) {
  if (A.cols() != 3) {
    y.noalias() = A * x;
    return;
  }
  if (A.rows() == 1) {
    y[0] = std::fma(A(0, 2), x[2], std::fma(A(0, 1), x[1], A(0, 0) * x[0]));
    return;
  }
  for (Eigen::Index i = 0; i < A.rows(); ++i) y[i] = std::fma(A(i, 2), x[2], std::fma(A(i, 0), x[0], A(i, 1) * x[1]));
}

}  // namespace fjk
