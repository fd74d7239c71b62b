#include "io/butterworth_filter.h"

#include <algorithm>
#include <cmath>
#include <complex>
#include <sstream>
#include <stdexcept>
#include <string>

#include <Eigen/Dense>

#include "engine/units.h"

namespace tessera {
namespace {

using Complex = std::complex<double>;

// numpy.poly: coefficients of prod(z - r_k), highest power first, built by
// successive convolution in the order the roots are given.
std::vector<Complex> PolyFromRoots(const std::vector<Complex>& roots) {
  std::vector<Complex> c{Complex(1.0, 0.0)};
  for (const Complex& r : roots) {
    std::vector<Complex> next(c.size() + 1, Complex(0.0, 0.0));
    for (std::size_t i = 0; i < c.size(); ++i) {
      next[i] += c[i];
      next[i + 1] -= c[i] * r;
    }
    c = std::move(next);
  }
  return c;
}

// Copies b and a normalised by a[0] and zero-padded to a common length.
void NormalisedCopies(const std::vector<double>& b, const std::vector<double>& a,
                      std::vector<double>* bn, std::vector<double>* an) {
  if (b.empty() || a.empty()) {
    throw std::invalid_argument("filter: b and a must be non-empty");
  }
  if (a[0] == 0.0 || !std::isfinite(a[0])) {
    throw std::invalid_argument("filter: a[0] must be finite and non-zero");
  }
  const std::size_t n = std::max(a.size(), b.size());
  bn->assign(n, 0.0);
  an->assign(n, 0.0);
  for (std::size_t i = 0; i < b.size(); ++i) (*bn)[i] = b[i] / a[0];
  for (std::size_t i = 0; i < a.size(); ++i) (*an)[i] = a[i] / a[0];
}

// Direct form II transposed on normalised, equal-length coefficients; z is
// the state (size n-1), updated in place.
void FilterInPlace(const std::vector<double>& b, const std::vector<double>& a,
                   std::vector<double>* z, std::vector<double>* x) {
  const std::size_t n = b.size();
  std::vector<double>& s = *z;
  for (double& v : *x) {
    const double xn = v;
    if (n == 1) {
      v = b[0] * xn;
      continue;
    }
    const double yn = s[0] + b[0] * xn;
    for (std::size_t j = 1; j + 1 < n; ++j) {
      s[j - 1] = s[j] + xn * b[j] - yn * a[j];
    }
    s[n - 2] = xn * b[n - 1] - yn * a[n - 1];
    v = yn;
  }
}

}  // namespace

FilterCoefficients DesignButterworthLowPass(double cutoff_hz, double sample_rate_hz, int order) {
  if (!(std::isfinite(sample_rate_hz) && sample_rate_hz > 0.0)) {
    std::ostringstream msg;
    msg << "DesignButterworthLowPass: sample rate must be positive and finite, got "
        << sample_rate_hz << " Hz";
    throw std::invalid_argument(msg.str());
  }
  const double nyquist_hz = 0.5 * sample_rate_hz;
  // A cutoff within kNyquistTolerance (relative) of fs/2 is at fs/2: a
  // sample rate taken from sample times written in decimal is exact only to
  // its last bits (0.01 s steps can read as 100.00000000000002 Hz), and a
  // cutoff of 50 Hz at 100 Hz must not pass on that rounding.
  constexpr double kNyquistTolerance = 1e-9;
  if (!(std::isfinite(cutoff_hz) && cutoff_hz > 0.0 &&
        cutoff_hz < nyquist_hz * (1.0 - kNyquistTolerance))) {
    std::ostringstream msg;
    msg << "DesignButterworthLowPass: cutoff must satisfy 0 < fc < fs/2 = " << nyquist_hz
        << " Hz, got " << cutoff_hz << " Hz";
    throw std::invalid_argument(msg.str());
  }
  if (order < 1 || order > 8) {
    throw std::invalid_argument("DesignButterworthLowPass: order must be in [1, 8], got " +
                                std::to_string(order));
  }
  const double wn = cutoff_hz / nyquist_hz;  // MATLAB's normalised cut-off, 0 < wn < 1
  constexpr double kPi = units::kPi;

  // scipy.signal.buttap: no zeros, poles -exp(i pi m / (2N)), m = -N+1, -N+3, ..., N-1.
  std::vector<Complex> poles;
  for (int m = -order + 1; m < order; m += 2) {
    poles.push_back(-std::exp(Complex(0.0, kPi * m / (2.0 * order))));
  }
  // Prewarp with the normalised "sample rate" fs = 2 that butter uses:
  // warped = 2 fs tan(pi wn / fs).
  constexpr double kFs = 2.0;
  const double warped = 2.0 * kFs * std::tan(kPi * wn / kFs);
  // lp2lp_zpk: scale poles, gain *= warped^(number of poles - zeros).
  double gain = 1.0;
  for (Complex& p : poles) {
    p *= warped;
    gain *= warped;
  }
  // bilinear_zpk: z = (2 fs + s) / (2 fs - s); zeros at infinity map to z = -1.
  const double fs2 = 2.0 * kFs;
  Complex denom_prod(1.0, 0.0);
  std::vector<Complex> z_poles;
  for (const Complex& p : poles) {
    z_poles.push_back((fs2 + p) / (fs2 - p));
    denom_prod *= (fs2 - p);
  }
  const double z_gain = gain * (Complex(1.0, 0.0) / denom_prod).real();
  const std::vector<Complex> z_zeros(poles.size(), Complex(-1.0, 0.0));

  // zpk2tf: b = k poly(zeros), a = poly(poles), real parts (conjugate pairs).
  const std::vector<Complex> bc = PolyFromRoots(z_zeros);
  const std::vector<Complex> ac = PolyFromRoots(z_poles);
  FilterCoefficients f;
  for (const Complex& c : bc) f.b.push_back(z_gain * c.real());
  for (const Complex& c : ac) f.a.push_back(c.real());
  return f;
}

std::vector<double> LFilterZi(const std::vector<double>& b, const std::vector<double>& a) {
  std::vector<double> bn, an;
  NormalisedCopies(b, a, &bn, &an);
  const std::size_t n = bn.size();
  if (n == 1) return {};
  const int m = static_cast<int>(n - 1);
  // Solve zi = A^T-companion form: (I - companion(a)^T) zi = b[1:] - a[1:] b[0].
  // det(I - companion(a)) = sum(a): a pole at z = 1 has no steady state.
  double sum_a = 0.0, sum_abs_a = 0.0;
  for (double v : an) {
    sum_a += v;
    sum_abs_a += std::abs(v);
  }
  if (std::abs(sum_a) <= 1e-14 * sum_abs_a) {
    throw std::invalid_argument("LFilterZi: filter has a pole at z = 1 (sum(a) == 0)");
  }
  Eigen::MatrixXd i_minus_a = Eigen::MatrixXd::Identity(m, m);
  // companion(a): first row -a[1:]/a[0], ones on the sub-diagonal. Transposed:
  // first column -a[1:], ones on the super-diagonal.
  for (int r = 0; r < m; ++r) i_minus_a(r, 0) -= -an[r + 1];
  for (int r = 0; r + 1 < m; ++r) i_minus_a(r, r + 1) -= 1.0;
  Eigen::VectorXd rhs(m);
  for (int r = 0; r < m; ++r) rhs(r) = bn[r + 1] - an[r + 1] * bn[0];
  const Eigen::VectorXd zi = i_minus_a.partialPivLu().solve(rhs);
  return std::vector<double>(zi.data(), zi.data() + m);
}

std::vector<double> FilterForward(const std::vector<double>& b, const std::vector<double>& a,
                                  const std::vector<double>& x, const std::vector<double>& zi,
                                  std::vector<double>* zf) {
  std::vector<double> bn, an;
  NormalisedCopies(b, a, &bn, &an);
  const std::size_t state_size = bn.size() - 1;
  std::vector<double> z(state_size, 0.0);
  if (!zi.empty()) {
    if (zi.size() != state_size) {
      throw std::invalid_argument("FilterForward: zi must have max(len a, len b) - 1 = " +
                                  std::to_string(state_size) + " entries, got " +
                                  std::to_string(zi.size()));
    }
    z = zi;
  }
  std::vector<double> y = x;
  FilterInPlace(bn, an, &z, &y);
  if (zf != nullptr) *zf = z;
  return y;
}

std::size_t FiltFiltPadLength(const std::vector<double>& b, const std::vector<double>& a) {
  const std::size_t n = std::max(a.size(), b.size());
  return n == 0 ? 0 : 3 * (n - 1);
}

std::vector<double> FiltFilt(const std::vector<double>& b, const std::vector<double>& a,
                             const std::vector<double>& x) {
  std::vector<double> bn, an;
  NormalisedCopies(b, a, &bn, &an);
  const std::size_t padlen = FiltFiltPadLength(b, a);
  const std::size_t n = x.size();
  if (n <= padlen) {
    throw std::invalid_argument("FiltFilt: signal has " + std::to_string(n) +
                                " samples; needs more than 3*(filter order) = " +
                                std::to_string(padlen));
  }
  const std::vector<double> zi = LFilterZi(bn, an);

  // Odd extension (scipy.signal._arraytools.odd_ext).
  std::vector<double> ext;
  ext.reserve(n + 2 * padlen);
  for (std::size_t k = padlen; k >= 1; --k) ext.push_back(2.0 * x[0] - x[k]);
  ext.insert(ext.end(), x.begin(), x.end());
  for (std::size_t k = 1; k <= padlen; ++k) ext.push_back(2.0 * x[n - 1] - x[n - 1 - k]);

  // Forward pass from the step steady state scaled by the first sample.
  std::vector<double> z(zi.size());
  const double x0 = ext.front();
  for (std::size_t i = 0; i < zi.size(); ++i) z[i] = zi[i] * x0;
  FilterInPlace(bn, an, &z, &ext);

  // Backward pass, likewise from the (new) first sample.
  std::reverse(ext.begin(), ext.end());
  const double y0 = ext.front();
  for (std::size_t i = 0; i < zi.size(); ++i) z[i] = zi[i] * y0;
  FilterInPlace(bn, an, &z, &ext);
  std::reverse(ext.begin(), ext.end());

  return std::vector<double>(ext.begin() + static_cast<std::ptrdiff_t>(padlen),
                             ext.begin() + static_cast<std::ptrdiff_t>(padlen + n));
}

}  // namespace tessera
