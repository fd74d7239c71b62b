#include "calibrate/idisp_projection.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace tessera {

ProjectedIdisp ProjectTrialResiduals(double idisp_sim, double lower, double upper, int count,
                                     double* residuals) {
  if (!(lower <= upper)) throw std::invalid_argument("ProjectTrialResiduals: lower > upper");
  if (count < 0) throw std::invalid_argument("ProjectTrialResiduals: count < 0");
  ProjectedIdisp p;
  p.idisp = idisp_sim;
  if (count == 0) return p;
  double sum = 0.0;
  for (int i = 0; i < count; ++i) sum += residuals[i];
  if (!std::isfinite(sum)) return p;
  const double unclamped = idisp_sim - sum / count;
  p.idisp = std::clamp(unclamped, lower, upper);
  p.clamped = p.idisp != unclamped;
  const double shift = p.idisp - idisp_sim;
  for (int i = 0; i < count; ++i) residuals[i] += shift;
  return p;
}

void ProjectTrialJacobian(const ProjectedIdisp& projection, int count, int columns,
                          double* jacobian) {
  if (count < 0 || columns < 0) throw std::invalid_argument("ProjectTrialJacobian: negative size");
  if (projection.clamped || count == 0) return;
  for (int c = 0; c < columns; ++c) {
    double sum = 0.0;
    for (int i = 0; i < count; ++i) sum += jacobian[static_cast<size_t>(i) * columns + c];
    const double mean = sum / count;
    for (int i = 0; i < count; ++i) jacobian[static_cast<size_t>(i) * columns + c] -= mean;
  }
}

}  // namespace tessera
