#pragma once
// The standard errors of a rank-deficient-safe covariance, floored where its
// pseudo-inverse drops a direction.
//
// Law. Ceres's DENSE_SVD covariance with null_space_rank = -1 inverts
// J^T J = V diag(sigma^2) V^T over the directions with
// sigma_k^2 >= c sigma_max^2 (c = min_reciprocal_condition_number) and
// gives every other direction variance 0, where its true variance is
// scale / sigma_k^2 >= scale / sigma_c^2, sigma_c = sqrt(c) sigma_max
// (scale: the residual variance times the autocorrelation factor; units of
// the unknowns squared). A parameter i with a share V(i, k) of a dropped
// direction k therefore has at least the variance V(i, k)^2 scale /
// sigma_c^2, and a standard error at least
//     |V(i, k)| sqrt(scale) / sigma_c,
// which ApplyDroppedDirectionFloor makes the floor of standard_error[i]
// (the largest over the dropped directions). The directions kept add
// nothing: their variance is in the pseudo-inverse already.
//
// singular_values: J's, descending (Eigen::JacobiSVD's order), n of them;
// V: n x n, its right singular vectors as columns; standard_error: n
// entries, in the unknowns' units (log units for a log-scaled parameter).
// @throws std::invalid_argument for mismatched sizes or c outside (0, 1).
#include <vector>

#include <Eigen/Dense>

namespace tessera {

void ApplyDroppedDirectionFloor(const Eigen::VectorXd& singular_values, const Eigen::MatrixXd& V,
                                double min_reciprocal_condition_number, double scale,
                                std::vector<double>* standard_error);

}  // namespace tessera
