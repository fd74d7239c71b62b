#include "calibrate/residual_signature.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>

#include <Eigen/Dense>

#include "engine/units.h"

namespace tessera {
namespace {

constexpr const char* kTermNames[4] = {"offset", "drift", "gain", "lag"};
// A simulated curve whose range is below this fraction of its largest |value|
// is still to rounding.
constexpr double kConstantRegressor = 1e-12;

double Rms(const Eigen::VectorXd& v) {
  return v.size() > 0 ? std::sqrt(v.squaredNorm() / static_cast<double>(v.size())) : NAN;
}

// RMS of r over the samples where keep(i) holds; NaN where none does.
template <typename Keep>
double RmsWhere(const Eigen::VectorXd& r, Keep keep) {
  double sum = 0.0;
  int n = 0;
  for (Eigen::Index i = 0; i < r.size(); ++i) {
    if (!keep(i)) continue;
    sum += r[i] * r[i];
    ++n;
  }
  return n > 0 ? std::sqrt(sum / n) : NAN;
}

}  // namespace

const ResidualSignatureTerm* ResidualSignature::Term(const std::string& name) const {
  for (const ResidualSignatureTerm& t : terms)
    if (t.name == name) return &t;
  return nullptr;
}

ResidualSignature ComputeResidualSignature(const std::vector<double>& time,
                                           const std::vector<double>& simulated,
                                           const std::vector<double>& measured) {
  if (time.size() != simulated.size() || time.size() != measured.size())
    throw std::invalid_argument("ComputeResidualSignature: time, simulated and measured differ in size");
  ResidualSignature sig;
  const int m = static_cast<int>(time.size());
  sig.samples = m;
  if (m < kMinResidualSignatureSamples) {
    sig.message = "fewer than " + std::to_string(kMinResidualSignatureSamples) + " compared samples";
    return sig;
  }
  for (int i = 0; i < m; ++i) {
    if (!std::isfinite(time[i]) || !std::isfinite(simulated[i]) || !std::isfinite(measured[i])) {
      sig.message = "a compared sample is not finite";
      return sig;
    }
    if (i > 0 && !(time[i] > time[i - 1])) {
      sig.message = "the sample times do not increase";
      return sig;
    }
  }
  const Eigen::Map<const Eigen::VectorXd> t(time.data(), m), s(simulated.data(), m),
      y(measured.data(), m);
  const Eigen::VectorXd r = s - y;
  // ds/dt: central differences inside, one-sided at the ends.
  Eigen::VectorXd ds(m);
  ds[0] = (s[1] - s[0]) / (t[1] - t[0]);
  ds[m - 1] = (s[m - 1] - s[m - 2]) / (t[m - 1] - t[m - 2]);
  for (int i = 1; i + 1 < m; ++i) ds[i] = (s[i + 1] - s[i - 1]) / (t[i + 1] - t[i - 1]);

  sig.rms = Rms(r);
  sig.loading_rms = RmsWhere(r, [&](Eigen::Index i) { return ds[i] > 0.0; });
  sig.unloading_rms = RmsWhere(r, [&](Eigen::Index i) { return ds[i] < 0.0; });
  const double s_min = s.minCoeff(), s_max = s.maxCoeff(), range = s_max - s_min;
  sig.peak_rms = RmsWhere(r, [&](Eigen::Index i) { return s[i] >= s_max - 0.25 * range; });
  sig.trough_rms = RmsWhere(r, [&](Eigen::Index i) { return s[i] <= s_min + 0.25 * range; });
  const double t0 = t[0], span = t[m - 1] - t[0];
  for (int third = 0; third < 3; ++third)
    sig.thirds_rms[third] = RmsWhere(r, [&](Eigen::Index i) {
      return std::min(2, static_cast<int>(3.0 * (t[i] - t0) / span)) == third;
    });
  sig.ok = true;

  sig.terms.resize(4);
  for (int k = 0; k < 4; ++k) sig.terms[k] = {kTermNames[k], NAN, 0.0};
  sig.remainder_rms = sig.rms;
  Eigen::MatrixXd x(m, 4);
  x.col(0).setOnes();
  x.col(1) = t.array() - t.mean();
  x.col(2) = s.array() - s.mean();
  x.col(3) = ds;
  // A model curve still to rounding (its range within kConstantRegressor of
  // its size) has no gain or lag to fit: both are left out. The offset and
  // the drift (the times increase) are always kept.
  const bool still = !(range > kConstantRegressor * s.cwiseAbs().maxCoeff());
  std::vector<int> kept = {0, 1};
  if (!still) kept.insert(kept.end(), {2, 3});
  Eigen::VectorXd scale = Eigen::VectorXd::Zero(4);
  const int n = static_cast<int>(kept.size());
  Eigen::MatrixXd a(m, n);
  for (int j = 0; j < n; ++j) {
    scale[kept[j]] = Rms(x.col(kept[j]));
    a.col(j) = x.col(kept[j]) / scale[kept[j]];
  }
  // Separable only where no kept regressor is nearly a combination of the
  // others. From A P = Q R: N = A^T A = P R^T R P^T, so (N^-1)_kk is the
  // squared norm of R^-1's row for column k, and the inflation N_kk (N^-1)_kk
  // (>= 1 exactly; N_kk = m for unit-RMS columns).
  const Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(a);
  int worst = -1;
  if (qr.rank() < n) {
    sig.max_variance_inflation = INFINITY;
  } else {
    const Eigen::MatrixXd r_inverse = qr.matrixR()
                                          .topLeftCorner(n, n)
                                          .triangularView<Eigen::Upper>()
                                          .solve(Eigen::MatrixXd::Identity(n, n));
    for (int i = 0; i < n; ++i) {
      const int j = qr.colsPermutation().indices()[i];  // A's column at R's position i
      double vif = static_cast<double>(m) * r_inverse.row(i).squaredNorm();
      if (!(vif >= 1.0 - 1e-9)) vif = INFINITY;  // rounding made it meaningless
      if (worst < 0 || vif > sig.max_variance_inflation) {
        sig.max_variance_inflation = vif;
        worst = kept[j];
      }
    }
  }
  if (!(sig.max_variance_inflation <= kMaxVarianceInflation)) {
    char buf[160];
    if (worst >= 0)
      std::snprintf(buf, sizeof(buf), "the %s regressor is nearly a combination of the others, variance inflation %.3g > %.3g",
                    kTermNames[worst], sig.max_variance_inflation, kMaxVarianceInflation);
    else
      std::snprintf(buf, sizeof(buf), "the regressors are linearly dependent on these samples");
    sig.terms_message = std::string("the terms are not separable on this curve (") + buf +
                        "); on a ramp ds/dt is nearly constant, so a lag reads as an offset";
    return sig;
  }
  const Eigen::VectorXd c = qr.solve(r);
  Eigen::VectorXd fitted = Eigen::VectorXd::Zero(m);
  for (int j = 0; j < n; ++j) {
    const int k = kept[j];
    const Eigen::VectorXd part = c[j] * a.col(j);
    fitted += part;
    sig.terms[k].coefficient = c[j] / scale[k];
    sig.terms[k].rms = Rms(part);
  }
  sig.terms_separable = true;
  const Eigen::VectorXd remainder = r - fitted;
  sig.remainder_rms = Rms(remainder);
  const double ss = r.squaredNorm();
  sig.explained_fraction = ss > 0.0 ? 1.0 - remainder.squaredNorm() / ss : 0.0;
  int largest = 0;
  for (int k = 1; k < 4; ++k)
    if (sig.terms[k].rms > sig.terms[largest].rms) largest = k;
  if (sig.terms[largest].rms > 0.0) sig.largest_term = sig.terms[largest].name;
  return sig;
}

ResidualSignature ComputeResidualSignature(const ErrorMeasures& errors) {
  return ComputeResidualSignature(errors.time, errors.simulated, errors.measured);
}

JsonValue ResidualSignatureToJson(const ResidualSignature& s) {
  JsonValue j = JsonValue::Object();
  j.Set("ok", s.ok);
  if (!s.ok) {
    j.Set("message", s.message);
    return j;
  }
  j.Set("samples", s.samples);
  j.Set("rms_mm", units::MToMm(s.rms));
  j.Set("loading_rms_mm", units::MToMm(s.loading_rms));
  j.Set("unloading_rms_mm", units::MToMm(s.unloading_rms));
  j.Set("peak_rms_mm", units::MToMm(s.peak_rms));
  j.Set("trough_rms_mm", units::MToMm(s.trough_rms));
  j.Set("thirds_rms_mm", JsonValue::Numbers({units::MToMm(s.thirds_rms[0]),
                                             units::MToMm(s.thirds_rms[1]),
                                             units::MToMm(s.thirds_rms[2])}));
  j.Set("terms_separable", s.terms_separable);
  j.Set("max_variance_inflation", s.max_variance_inflation);
  if (!s.terms_separable) {
    j.Set("terms_message", s.terms_message);
    return j;
  }
  const char* coefficient_keys[4] = {"offset_mm", "drift_mm_per_s", "gain", "lag_s"};
  const double to_output[4] = {units::MToMm(1.0), units::MToMm(1.0), 1.0, 1.0};
  for (int k = 0; k < 4; ++k) j.Set(coefficient_keys[k], s.terms[k].coefficient * to_output[k]);
  for (int k = 0; k < 4; ++k) j.Set(s.terms[k].name + "_rms_mm", units::MToMm(s.terms[k].rms));
  j.Set("remainder_rms_mm", units::MToMm(s.remainder_rms));
  j.Set("explained_fraction", s.explained_fraction);
  j.Set("largest_term", s.largest_term);
  return j;
}

}  // namespace tessera
