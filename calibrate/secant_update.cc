#include "calibrate/secant_update.h"

#include <stdexcept>

namespace tessera {

bool SecantUpdate(const Eigen::Ref<const Eigen::VectorXd>& u0, const Eigen::Ref<const Eigen::VectorXd>& r0,
                  const Eigen::Ref<const Eigen::VectorXd>& u1, const Eigen::Ref<const Eigen::VectorXd>& r1,
                  Eigen::Ref<RowMajorMatrix> J) {
  if (u0.size() != J.cols() || u1.size() != J.cols() || r0.size() != J.rows() || r1.size() != J.rows())
    throw std::invalid_argument("SecantUpdate: sizes do not match the Jacobian");
  const Eigen::VectorXd s = u1 - u0;
  const double ss = s.squaredNorm();
  if (!(ss > 0.0)) return false;
  J += ((r1 - r0 - J * s) / ss) * s.transpose();
  return true;
}

}  // namespace tessera
