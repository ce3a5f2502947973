#pragma once
// Corner distortion residuals of the smoothing objective, templated on the scalar so that Ceres
// can differentiate them automatically (ceres::Jet) and plain code can evaluate them (double).
// Ceres-free on purpose: the functors need only +, -, *, /, comparisons, sqrt and cbrt (ADL).
//
// Corner frame (Verdict's convention): A = [e1 e2 e3], e_i = x(n_i) - x(c), where c is a hex
// corner and n_1..n_3 its neighbours in kCornerNeighbours order (src/hex_mesh.hpp);
// G = A^T A, det = det(A) = e1 . (e2 x e3) > 0 for a valid corner.
//
// Oddy (Verdict's corner Oddy):  oddy = (|G|_F^2 - tr(G)^2 / 3) / det^(4/3).
//   |G|_F^2 - tr(G)^2 / 3 = |D|_F^2 with D = G - tr(G)/3 I the deviatoric part of G, so
//   r = [ s G12, s G13, s G23, (D11 - D22) / s, sqrt(3/2) (D11 + D22) ] / det^(2/3),  s = sqrt(2)
//   has |r|^2 = oddy exactly. Five residuals and no square root of the metric: smooth at the
//   optimum oddy = 0 (any scaled rotation, e.g. the unit cube corner), scale invariant.
//
// Condition number (Verdict's corner condition):  kappa = |A|_F |A^-1|_F / 3
//   = sqrt(|A|_F^2 (|e1 x e2|^2 + |e2 x e3|^2 + |e3 x e1|^2)) / (3 det) >= 1;  r = kappa - 1.
//
// Untangling (Escobar et al., "Simultaneous untangling and smoothing of tetrahedral meshes", 2003):
// neither metric can start from a flat or inverted corner (Oddy is infinite there, and its
// numerator |D|^2 is even zero on a mirrored cube corner, so it cannot tell inverted from valid).
// The first phase minimises the regularised mean ratio instead,
//   eta = |A|_F^2 / (3 h(det)^(2/3)),   h(det) = (det + sqrt(det^2 + 4 delta^2)) / 2 > 0,
// with residual r = sqrt(eta) (|A|_F > 0 unless all three edges vanish). h is smooth and positive
// through inversion and h -> det for det >> delta, so eta is finite everywhere, grows without bound
// as a corner inverts further, and its gradient pushes det up. delta > 0, world units cubed.
//
// The pure metrics (Oddy, condition) are undefined at det <= 0: their evaluation then fails, and
// Ceres rejects the step that led there.
#include <cmath>

namespace hf {

// Residual count per corner of each objective.
inline constexpr int kOddyResiduals = 5;
inline constexpr int kConditionResiduals = 1;
inline constexpr int kUntangleResiduals = 1;

namespace oddy_detail {

// Edge vectors e[i][k] (component k of e_i); returns det(A).
template <typename T>
T corner_frame(const T* c, const T* n1, const T* n2, const T* n3, T e[3][3]) {
  for (int k = 0; k < 3; ++k) {
    e[0][k] = n1[k] - c[k];
    e[1][k] = n2[k] - c[k];
    e[2][k] = n3[k] - c[k];
  }
  return e[0][0] * (e[1][1] * e[2][2] - e[1][2] * e[2][1]) - e[0][1] * (e[1][0] * e[2][2] - e[1][2] * e[2][0]) +
         e[0][2] * (e[1][0] * e[2][1] - e[1][1] * e[2][0]);
}

template <typename T>
T dot3(const T* a, const T* b) {
  return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

}  // namespace oddy_detail

namespace oddy_detail {

// Oddy residuals from the corner's edge vectors, det > 0 and cbrt(det)^-2 given.
template <typename T>
void oddy_from_frame(const T e[3][3], const T& scale, T* r) {
  const T g11 = dot3(e[0], e[0]), g22 = dot3(e[1], e[1]), g33 = dot3(e[2], e[2]);
  const T g12 = dot3(e[0], e[1]), g13 = dot3(e[0], e[2]), g23 = dot3(e[1], e[2]);
  const T third_trace = (g11 + g22 + g33) / T(3.0);
  const T d11 = g11 - third_trace, d22 = g22 - third_trace;
  const double s2 = std::sqrt(2.0);
  r[0] = T(s2) * g12 * scale;
  r[1] = T(s2) * g13 * scale;
  r[2] = T(s2) * g23 * scale;
  r[3] = (d11 - d22) * T(1.0 / s2) * scale;
  r[4] = (d11 + d22) * T(std::sqrt(1.5)) * scale;
}

}  // namespace oddy_detail

// Oddy residuals (5) of one corner; false where det <= 0. See the header comment.
template <typename T>
bool oddy_corner_residual(const T* c, const T* n1, const T* n2, const T* n3, T* r) {
  using std::cbrt;
  T e[3][3];
  const T det = oddy_detail::corner_frame(c, n1, n2, n3, e);
  if (!(det > T(0.0))) return false;
  const T cr = cbrt(det);
  oddy_detail::oddy_from_frame(e, T(1.0) / (cr * cr), r);
  return true;
}

// Condition-number residual (1) of one corner: kappa - 1; false where det <= 0.
template <typename T>
bool condition_corner_residual(const T* c, const T* n1, const T* n2, const T* n3, T* r) {
  using std::sqrt;
  T e[3][3];
  const T det = oddy_detail::corner_frame(c, n1, n2, n3, e);
  if (!(det > T(0.0))) return false;
  const T frob2 = oddy_detail::dot3(e[0], e[0]) + oddy_detail::dot3(e[1], e[1]) + oddy_detail::dot3(e[2], e[2]);
  T adj2 = T(0.0);
  for (int i = 0; i < 3; ++i) {
    const T* a = e[i];
    const T* b = e[(i + 1) % 3];
    const T x = a[1] * b[2] - a[2] * b[1], y = a[2] * b[0] - a[0] * b[2], z = a[0] * b[1] - a[1] * b[0];
    adj2 += x * x + y * y + z * z;
  }
  r[0] = sqrt(frob2 * adj2) / (T(3.0) * det) - T(1.0);
  return true;
}

// Untangling residual (1) of one corner: sqrt of the regularised mean ratio; delta > 0.
template <typename T>
bool untangle_corner_residual(const T* c, const T* n1, const T* n2, const T* n3, double delta, T* r) {
  using std::cbrt;
  using std::sqrt;
  T e[3][3];
  const T det = oddy_detail::corner_frame(c, n1, n2, n3, e);
  // h = (det + s) / 2 = 2 delta^2 / (s - det): the second form has no cancellation for det < 0.
  const T s = sqrt(det * det + T(4.0 * delta * delta));
  const T h = det >= T(0.0) ? (det + s) * T(0.5) : T(2.0 * delta * delta) / (s - det);
  const T frob2 = oddy_detail::dot3(e[0], e[0]) + oddy_detail::dot3(e[1], e[1]) + oddy_detail::dot3(e[2], e[2]);
  r[0] = sqrt(frob2 / T(3.0)) / cbrt(h);
  return true;
}

// Hand-written derivatives of the Oddy and untangling residuals (faster than automatic ones; checked
// against ceres::GradientChecker). d[m][k][j] = d r_m / d e_k[j], e_k the corner's edge vectors;
// with respect to the nodes: d r / d x(n_k) = d[.][k], d r / d x(c) = -sum_k d[.][k].
//
// Oddy: r = L g / det^(2/3) with g the entries of G and L the fixed map of the header comment, so
//   d r_m / d e_k = (d (L g)_m / d e_k) / det^(2/3) - (2/3) r_m cof_k / det,
//   cof_0 = e1 x e2... (d det / d e_k), d G_ij / d e_k = delta_ik e_j + delta_jk e_i.
// Untangling: r = sqrt(F / 3) h^(-1/3), F = |A|_F^2, dh/d det = h / s with s = sqrt(det^2 + 4 delta^2):
//   d r / d e_k = r (e_k / F - cof_k / (3 s)).
using EdgeDerivatives = double[3][3];  // [k][j]

namespace oddy_detail {

inline void cofactors(const double e[3][3], double cof[3][3]) {
  for (int k = 0; k < 3; ++k) {
    const double* a = e[(k + 1) % 3];
    const double* b = e[(k + 2) % 3];
    cof[k][0] = a[1] * b[2] - a[2] * b[1];
    cof[k][1] = a[2] * b[0] - a[0] * b[2];
    cof[k][2] = a[0] * b[1] - a[1] * b[0];
  }
}

}  // namespace oddy_detail

inline bool oddy_corner_residual_and_derivatives(const double* c, const double* n1, const double* n2,
                                                 const double* n3, double* r, EdgeDerivatives* d) {
  double e[3][3];
  const double det = oddy_detail::corner_frame(c, n1, n2, n3, e);
  if (!(det > 0.0)) return false;
  const double cr = std::cbrt(det);
  const double s = 1.0 / (cr * cr);
  oddy_detail::oddy_from_frame(e, s, r);
  if (!d) return true;
  double cof[3][3];
  oddy_detail::cofactors(e, cof);
  const double s2 = std::sqrt(2.0) * s, s6 = 2.0 / std::sqrt(6.0) * s;
  for (int m = 0; m < kOddyResiduals; ++m)
    for (int k = 0; k < 3; ++k)
      for (int j = 0; j < 3; ++j) d[m][k][j] = -(2.0 / 3.0) * r[m] * cof[k][j] / det;
  for (int j = 0; j < 3; ++j) {
    d[0][0][j] += s2 * e[1][j];  // sqrt2 G01
    d[0][1][j] += s2 * e[0][j];
    d[1][0][j] += s2 * e[2][j];  // sqrt2 G02
    d[1][2][j] += s2 * e[0][j];
    d[2][1][j] += s2 * e[2][j];  // sqrt2 G12
    d[2][2][j] += s2 * e[1][j];
    d[3][0][j] += s2 * e[0][j];  // (G00 - G11) / sqrt2
    d[3][1][j] -= s2 * e[1][j];
    d[4][0][j] += s6 * e[0][j];  // (G00 + G11 - 2 G22) / sqrt6
    d[4][1][j] += s6 * e[1][j];
    d[4][2][j] -= 2.0 * s6 * e[2][j];
  }
  return true;
}

inline bool untangle_corner_residual_and_derivatives(const double* c, const double* n1, const double* n2,
                                                     const double* n3, double delta, double* r, EdgeDerivatives* d) {
  untangle_corner_residual(c, n1, n2, n3, delta, r);
  if (!d) return true;
  double e[3][3], cof[3][3];
  const double det = oddy_detail::corner_frame(c, n1, n2, n3, e);
  oddy_detail::cofactors(e, cof);
  const double f = oddy_detail::dot3(e[0], e[0]) + oddy_detail::dot3(e[1], e[1]) + oddy_detail::dot3(e[2], e[2]);
  const double s = std::sqrt(det * det + 4.0 * delta * delta);
  for (int k = 0; k < 3; ++k)
    for (int j = 0; j < 3; ++j) d[0][k][j] = r[0] * (e[k][j] / f - cof[k][j] / (3.0 * s));
  return true;
}

// Derivative of residual m with respect to node `slot` of the corner (0 = the corner itself,
// 1..3 = its neighbours), component j.
inline double node_derivative(const EdgeDerivatives* d, int m, int slot, int j) {
  return slot == 0 ? -(d[m][0][j] + d[m][1][j] + d[m][2][j]) : d[m][slot - 1][j];
}

// The functors Ceres differentiates.
struct OddyCornerFunctor {
  template <typename T>
  bool operator()(const T* c, const T* n1, const T* n2, const T* n3, T* r) const {
    return oddy_corner_residual(c, n1, n2, n3, r);
  }
};

struct ConditionCornerFunctor {
  template <typename T>
  bool operator()(const T* c, const T* n1, const T* n2, const T* n3, T* r) const {
    return condition_corner_residual(c, n1, n2, n3, r);
  }
};

// delta is read through a pointer so one shared cost function follows Escobar's rule round by round.
struct UntangleCornerFunctor {
  const double* delta;
  template <typename T>
  bool operator()(const T* c, const T* n1, const T* n2, const T* n3, T* r) const {
    return untangle_corner_residual(c, n1, n2, n3, *delta, r);
  }
};

}  // namespace hf
