#include "calibrate/covariance_floor.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace tessera {

void ApplyDroppedDirectionFloor(const Eigen::VectorXd& singular_values, const Eigen::MatrixXd& V,
                                double min_reciprocal_condition_number, double scale,
                                std::vector<double>* standard_error) {
  const Eigen::Index n = singular_values.size();
  if (V.rows() != n || V.cols() != n || static_cast<Eigen::Index>(standard_error->size()) != n)
    throw std::invalid_argument("ApplyDroppedDirectionFloor: sizes do not match");
  const double c = min_reciprocal_condition_number;
  if (!(c > 0.0 && c < 1.0))
    throw std::invalid_argument("ApplyDroppedDirectionFloor: the condition number must be in (0, 1)");
  if (n == 0) return;
  const double smax = singular_values.maxCoeff();
  if (!(smax > 0.0)) return;  // no information at all: nothing to floor against
  const double sigma_c = std::sqrt(c) * smax;
  for (Eigen::Index k = 0; k < n; ++k) {
    const double sk = singular_values(k);
    if (sk * sk >= c * smax * smax) continue;  // kept by the pseudo-inverse
    for (Eigen::Index i = 0; i < n; ++i)
      (*standard_error)[i] = std::max((*standard_error)[i], std::abs(V(i, k)) * std::sqrt(scale) / sigma_c);
  }
}

}  // namespace tessera
