// The two-unknown non-negative least squares of a pixel's (kd, ks) per channel for fixed shared
// parameters (varying/projection.cc): exact, in closed form.
#ifndef PHONGFIT_FIT_TWO_UNKNOWN_NNLS_H_
#define PHONGFIT_FIT_TWO_UNKNOWN_NNLS_H_

#include <limits>

namespace phongfit {

// The two-unknown non-negative least squares min ½xᵀAx − bᵀx over x = (kd, ks) ≥ 0, exactly
// (A = [a_uu a_uv; a_uv a_vv]): the unconstrained optimum where it is inside (the cost is convex,
// so it is then the answer), otherwise the lowest of the feasible faces (kd alone, ks alone, both
// 0), each a one-unknown problem. `free[j]`: x_j is off its bound (eliminated from the shared
// problem). A value no sample sees (a zero diagonal) takes its fallback. The interior is taken
// only where A⁻¹ is a finite number (below), as the elimination of both values needs it.
inline void SolveKdKs(double a_uu, double a_uv, double a_vv, double b_u, double b_v,
                      double kd_fallback, double ks_fallback, double* kd, double* ks,
                      bool free[2]) {
  const double det = a_uu * a_vv - a_uv * a_uv;
  free[0] = free[1] = false;
  // A⁻¹ = adj(A)/det, its diagonal the reciprocals of each value's curvature with the other
  // eliminated (det/a_vv for kd, det/a_uu for ks). Where det or either of those is below the
  // normal doubles, A is singular in floating point: the sums have lost their digits to underflow
  // and 1/det overflows (the owl at s = 2412, a lobe 1e-155 of its peak at every sample:
  // Σw·v² = 2e-310, det = 4e-310, an inverse of inf and a Schur complement of NaN). The faces,
  // one unknown each, need no inverse.
  constexpr double kMinNormal = std::numeric_limits<double>::min();
  if (det >= kMinNormal && det >= kMinNormal * a_uu && det >= kMinNormal * a_vv) {
    const double x0 = (a_vv * b_u - a_uv * b_v) / det, x1 = (a_uu * b_v - a_uv * b_u) / det;
    if (x0 > 0.0 && x1 > 0.0) {
      *kd = x0, *ks = x1;
      free[0] = free[1] = true;
      return;
    }
  }
  double best = 0.0;  // both at 0
  *kd = 0.0, *ks = 0.0;
  // One unknown x = b/a on its face costs −½·b²/a.
  if (a_uu > 0.0 && b_u > 0.0 && -0.5 * b_u * b_u / a_uu < best) {
    best = -0.5 * b_u * b_u / a_uu;
    *kd = b_u / a_uu, *ks = 0.0;
    free[0] = true, free[1] = false;
  }
  if (a_vv > 0.0 && b_v > 0.0 && -0.5 * b_v * b_v / a_vv < best) {
    *kd = 0.0, *ks = b_v / a_vv;
    free[0] = false, free[1] = true;
  }
  if (!(a_uu > 0.0)) *kd = kd_fallback;
  if (!(a_vv > 0.0)) *ks = ks_fallback;
}

}  // namespace phongfit

#endif  // PHONGFIT_FIT_TWO_UNKNOWN_NNLS_H_
