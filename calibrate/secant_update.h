#pragma once
// Broyden's rank-one secant update of a Jacobian (the "good" Broyden update,
// as in the secant Levenberg-Marquardt method of Madsen, Nielsen and
// Tingleff, "Methods for non-linear least squares problems", 2004, 3.4).
//
// Given J, the Jacobian of r(u) at u0, and the residuals r0 = r(u0) and
// r1 = r(u1) at a second point, the update
//     J+ = J + (y - J s) s^T / (s^T s),    s = u1 - u0,  y = r1 - r0,
// is the matrix nearest to J (Frobenius norm) that satisfies the secant
// condition J+ s = y: along s it takes the measured change of the residuals,
// across s (v with s^T v = 0) it keeps J v. For residuals linear in u it is
// exact along every step taken. Units: those of r per unit of u; no frame.
#include <Eigen/Core>

namespace tessera {

using RowMajorMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

// Applies the update to J (m x n) in place. A zero step leaves J unchanged
// and returns false.
bool SecantUpdate(const Eigen::Ref<const Eigen::VectorXd>& u0, const Eigen::Ref<const Eigen::VectorXd>& r0,
                  const Eigen::Ref<const Eigen::VectorXd>& u1, const Eigen::Ref<const Eigen::VectorXd>& r1,
                  Eigen::Ref<RowMajorMatrix> J);

}  // namespace tessera
