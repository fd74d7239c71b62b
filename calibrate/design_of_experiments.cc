#include "calibrate/design_of_experiments.h"

#include "calibrate/parallel_for.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <map>
#include <numeric>
#include <stdexcept>
#include <thread>

namespace tessera {
namespace {

// Generated factors' words over the base factors A..E (32-run designs); see
// the header for the sources.
const std::vector<std::vector<const char*>>& GeneratorTable() {
  static const std::vector<std::vector<const char*>> table = {
      /* 6 */ {"ABCDE"},
      /* 7 */ {"ABCD", "ABDE"},
      /* 8 */ {"ABC", "ABD", "BCDE"},
      /* 9 */ {"BCDE", "ACDE", "ABDE", "ABCE"},
      /* 10 */ {"ABCD", "ABCE", "ABDE", "ACDE", "BCDE"},
      /* 11 */ {"ABC", "BCD", "CDE", "ACD", "ADE", "BDE"},
      /* 12 */ {"ABC", "ABD", "ABE", "ACD", "ACE", "ADE", "BCD"},
      /* 13 */ {"ABC", "ABD", "ABE", "ACD", "ACE", "ADE", "BCD", "BCE"},
      /* 14 */ {"ABC", "ABD", "ABE", "ACD", "ACE", "ADE", "BCD", "BCE", "BDE"},
      /* 15 */ {"ABC", "ABD", "ABE", "ACD", "ACE", "ADE", "BCD", "BCE", "BDE", "CDE"},
      /* 16 */ {"ABC", "ABD", "ABE", "ACD", "ACE", "ADE", "BCD", "BCE", "BDE", "CDE", "ABCDE"},
  };
  return table;
}

std::string Roman(int r) {
  static const char* names[] = {"", "I", "II", "III", "IV", "V", "VI", "VII", "VIII", "IX", "X"};
  return r >= 0 && r <= 10 ? names[r] : std::to_string(r);
}

// Continued fraction of the incomplete beta (Numerical Recipes' betacf,
// modified Lentz).
double BetaContinuedFraction(double a, double b, double x) {
  const double tiny = 1e-300, eps = 1e-15;
  const double qab = a + b, qap = a + 1.0, qam = a - 1.0;
  double c = 1.0, d = 1.0 - qab * x / qap;
  if (std::abs(d) < tiny) d = tiny;
  d = 1.0 / d;
  double h = d;
  for (int m = 1; m <= 1000; ++m) {
    const int m2 = 2 * m;
    double aa = m * (b - m) * x / ((qam + m2) * (a + m2));
    d = 1.0 + aa * d;
    if (std::abs(d) < tiny) d = tiny;
    c = 1.0 + aa / c;
    if (std::abs(c) < tiny) c = tiny;
    d = 1.0 / d;
    h *= d * c;
    aa = -(a + m) * (qab + m) * x / ((a + m2) * (qap + m2));
    d = 1.0 + aa * d;
    if (std::abs(d) < tiny) d = tiny;
    c = 1.0 + aa / c;
    if (std::abs(c) < tiny) c = tiny;
    d = 1.0 / d;
    const double del = d * c;
    h *= del;
    if (std::abs(del - 1.0) < eps) break;
  }
  return h;
}

double Clamp(double v, double lo, double hi) { return std::min(hi, std::max(lo, v)); }

}  // namespace

// ---------------------------------------------------------------- designs

std::string FactorLetter(int index) {
  static const char* letters = "ABCDEFGHJKLMNOPQRSTUVWXYZ";
  if (index < 0 || index >= 25) return "X" + std::to_string(index + 1);
  return std::string(1, letters[index]);
}

namespace {

// A regular two-level fraction: base factors A.. in Yates order, the rest
// generated as products of base columns (words over the base letters).
TwoLevelDesign RegularFraction(int k, int base, const std::vector<const char*>& words) {
  TwoLevelDesign d;
  d.factors = k;
  d.runs = 1 << base;
  d.matrix.resize(d.runs, k);
  for (int r = 0; r < d.runs; ++r)
    for (int j = 0; j < base; ++j) d.matrix(r, j) = (r >> j) & 1 ? 1.0 : -1.0;
  if (k == base) {
    d.resolution = 0;
    d.name = "2^" + std::to_string(k) + " full factorial";
    return d;
  }
  for (int g = 0; g < k - base; ++g) {
    const std::string w = words[g];
    for (int r = 0; r < d.runs; ++r) {
      double v = 1.0;
      for (char c : w) v *= d.matrix(r, c - 'A');
      d.matrix(r, base + g) = v;
    }
    d.generators.push_back(FactorLetter(base + g) + "=" + w);
  }
  d.resolution = Resolution(d);
  d.name = "2^(" + std::to_string(k) + "-" + std::to_string(k - base) + ") " + Roman(d.resolution);
  return d;
}

}  // namespace

TwoLevelDesign ScreeningDesign(int k) {
  if (k < 1 || k > 16)
    throw std::invalid_argument("ScreeningDesign: 1..16 factors, not " + std::to_string(k));
  if (k <= 5) return RegularFraction(k, k, {});
  return RegularFraction(k, 5, GeneratorTable()[k - 6]);
}

TwoLevelDesign CcdFactorialDesign(int k) {
  if (k < 1 || k > 10)
    throw std::invalid_argument("CcdFactorialDesign: 1..10 factors, not " + std::to_string(k));
  // Resolution >= V fractions (no two-factor interaction aliased with a main
  // effect or another two-factor interaction), the smallest regular ones.
  switch (k) {
    case 6: return RegularFraction(6, 5, {"ABCDE"});                  // 2^(6-1) VI, 32
    case 7: return RegularFraction(7, 6, {"ABCDEF"});                 // 2^(7-1) VII, 64
    case 8: return RegularFraction(8, 6, {"ABCD", "ABEF"});           // 2^(8-2) V, 64
    case 9: return RegularFraction(9, 7, {"ACDFG", "BCEFG"});         // 2^(9-2) VI, 128
    case 10: return RegularFraction(10, 7, {"ABCG", "BCDE", "ACDF"}); // 2^(10-3) V, 128
    default: return RegularFraction(k, k, {});                        // full 2^k
  }
}

std::vector<std::vector<int>> DefiningRelation(const TwoLevelDesign& design) {
  // Generator words as bit masks over all factors.
  std::vector<std::uint32_t> gens;
  for (const std::string& g : design.generators) {
    const std::string lhs = g.substr(0, g.find('='));
    std::uint32_t mask = 0;
    for (int f = 0; f < design.factors; ++f)
      if (FactorLetter(f) == lhs) mask |= 1u << f;
    for (char c : g.substr(g.find('=') + 1)) mask |= 1u << (c - 'A');  // base factors A..E
    gens.push_back(mask);
  }
  std::vector<std::vector<int>> words;
  const std::uint32_t subsets = 1u << gens.size();
  for (std::uint32_t s = 1; s < subsets; ++s) {
    std::uint32_t w = 0;
    for (size_t g = 0; g < gens.size(); ++g)
      if (s >> g & 1) w ^= gens[g];
    std::vector<int> word;
    for (int f = 0; f < design.factors; ++f)
      if (w >> f & 1) word.push_back(f);
    words.push_back(word);
  }
  return words;
}

int Resolution(const TwoLevelDesign& design) {
  int r = 0;
  for (const std::vector<int>& w : DefiningRelation(design))
    if (r == 0 || static_cast<int>(w.size()) < r) r = static_cast<int>(w.size());
  return r;
}

Eigen::MatrixXd CentralCompositeDesign(int k, CcdType type, int center_points, double* alpha,
                                       CcdFactorial factorial) {
  if (k < 1 || k > 10)
    throw std::invalid_argument("CentralCompositeDesign: 1..10 factors, not " + std::to_string(k));
  if (center_points < 0) throw std::invalid_argument("CentralCompositeDesign: center_points < 0");
  const TwoLevelDesign cube =
      factorial == CcdFactorial::kFull ? RegularFraction(k, k, {}) : CcdFactorialDesign(k);
  const int nf = cube.runs;
  // Rotatable: alpha = F^(1/4), F the number of factorial points.
  const double a = type == CcdType::kFaceCentred ? 1.0 : std::pow(static_cast<double>(nf), 0.25);
  if (alpha) *alpha = a;
  Eigen::MatrixXd m = Eigen::MatrixXd::Zero(nf + 2 * k + center_points, k);
  m.topRows(nf) = cube.matrix;
  for (int j = 0; j < k; ++j) {
    m(nf + 2 * j, j) = -a;
    m(nf + 2 * j + 1, j) = a;
  }
  return m;
}

// ---------------------------------------------------------------- statistics

double RegularizedIncompleteBeta(double a, double b, double x) {
  if (!(a > 0) || !(b > 0) || !(x >= 0) || !(x <= 1))
    throw std::invalid_argument("RegularizedIncompleteBeta: a, b > 0 and 0 <= x <= 1 required");
  if (x == 0.0) return 0.0;
  if (x == 1.0) return 1.0;
  const double log_front = std::lgamma(a + b) - std::lgamma(a) - std::lgamma(b) +
                           a * std::log(x) + b * std::log1p(-x);
  const double front = std::exp(log_front);
  if (x < (a + 1.0) / (a + b + 2.0)) return front * BetaContinuedFraction(a, b, x) / a;
  return 1.0 - front * BetaContinuedFraction(b, a, 1.0 - x) / b;
}

double StudentTTwoSidedP(double t, double dof) {
  if (!(dof > 0)) throw std::invalid_argument("StudentTTwoSidedP: dof must be > 0");
  if (std::isnan(t)) return std::numeric_limits<double>::quiet_NaN();
  if (std::isinf(t)) return 0.0;
  return RegularizedIncompleteBeta(0.5 * dof, 0.5, dof / (dof + t * t));
}

double StudentTCdf(double t, double dof) {
  const double p = StudentTTwoSidedP(t, dof);
  return t >= 0 ? 1.0 - 0.5 * p : 0.5 * p;
}

MainEffects FitMainEffects(const Eigen::MatrixXd& x, const Eigen::VectorXd& y) {
  const int n = static_cast<int>(x.rows()), k = static_cast<int>(x.cols());
  MainEffects m;
  m.coefficients = Eigen::VectorXd::Zero(k + 1);
  m.standard_errors = Eigen::VectorXd::Constant(k + 1, std::numeric_limits<double>::infinity());
  m.t = Eigen::VectorXd::Zero(k + 1);
  m.p = Eigen::VectorXd::Ones(k + 1);
  m.dof = n - k - 1;
  if (y.size() != n) throw std::invalid_argument("FitMainEffects: one response per run expected");
  Eigen::MatrixXd a(n, k + 1);
  a.col(0).setOnes();
  a.rightCols(k) = x;
  Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(a);
  if (qr.rank() < k + 1) return m;
  m.coefficients = qr.solve(y);
  if (m.dof < 1) return m;
  const double rss = (y - a * m.coefficients).squaredNorm();
  m.residual_variance = rss / m.dof;
  const Eigen::MatrixXd inv = (a.transpose() * a).inverse();
  // Rounding floor: a residual variance this small relative to the response
  // is an exact fit.
  const double scale = std::max(1e-300, y.squaredNorm() / n);
  const bool exact = m.residual_variance <= 1e-26 * scale;
  for (int i = 0; i <= k; ++i) {
    const double b = m.coefficients(i);
    if (exact) {
      m.standard_errors(i) = 0.0;
      const bool zero = std::abs(b) <= 1e-12 * std::sqrt(scale);
      m.t(i) = zero ? 0.0 : std::copysign(std::numeric_limits<double>::infinity(), b);
      m.p(i) = zero ? 1.0 : 0.0;
      continue;
    }
    m.standard_errors(i) = std::sqrt(m.residual_variance * std::max(0.0, inv(i, i)));
    m.t(i) = b / m.standard_errors(i);
    m.p(i) = StudentTTwoSidedP(m.t(i), m.dof);
  }
  m.ok = true;
  return m;
}

Eigen::RowVectorXd QuadraticSurface::Terms(const Eigen::VectorXd& x) {
  const int k = static_cast<int>(x.size());
  Eigen::RowVectorXd t(NumTerms(k));
  int c = 0;
  t(c++) = 1.0;
  for (int i = 0; i < k; ++i) t(c++) = x(i);
  for (int i = 0; i < k; ++i) t(c++) = x(i) * x(i);
  for (int i = 0; i < k; ++i)
    for (int j = i + 1; j < k; ++j) t(c++) = x(i) * x(j);
  return t;
}

double QuadraticSurface::Value(const Eigen::VectorXd& x) const { return Terms(x).dot(coefficients); }

Eigen::MatrixXd QuadraticSurface::Hessian() const {
  Eigen::MatrixXd h = Eigen::MatrixXd::Zero(k, k);
  int c = 1 + k;
  for (int i = 0; i < k; ++i) h(i, i) = 2.0 * coefficients(c++);
  for (int i = 0; i < k; ++i)
    for (int j = i + 1; j < k; ++j) {
      h(i, j) = h(j, i) = coefficients(c++);
    }
  return h;
}

Eigen::VectorXd QuadraticSurface::Gradient(const Eigen::VectorXd& x) const {
  return coefficients.segment(1, k) + Hessian() * x;
}

bool FitQuadraticSurface(const Eigen::MatrixXd& x, const Eigen::VectorXd& y,
                         QuadraticSurface* surface, std::string* error) {
  const int n = static_cast<int>(x.rows()), k = static_cast<int>(x.cols());
  const int p = QuadraticSurface::NumTerms(k);
  auto fail = [&](const std::string& e) {
    if (error) *error = e;
    return false;
  };
  if (y.size() != n) return fail("one response per run expected");
  if (n < p) return fail(std::to_string(n) + " runs for " + std::to_string(p) + " coefficients");
  Eigen::MatrixXd a(n, p);
  for (int r = 0; r < n; ++r) a.row(r) = QuadraticSurface::Terms(x.row(r).transpose());
  Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(a);
  if (qr.rank() < p)
    return fail("the design determines " + std::to_string(qr.rank()) + " of " +
                std::to_string(p) + " coefficients");
  surface->k = k;
  surface->coefficients = qr.solve(y);
  return true;
}

Eigen::VectorXd MinimizeQuadraticOnBox(const QuadraticSurface& s, const Eigen::VectorXd& lower,
                                       const Eigen::VectorXd& upper, const Eigen::VectorXd& start,
                                       bool* stationary) {
  const int k = s.k;
  const Eigen::MatrixXd h = s.Hessian();
  const Eigen::VectorXd g = s.coefficients.segment(1, k);
  if (stationary) *stationary = false;
  Eigen::LLT<Eigen::MatrixXd> llt(h);
  Eigen::VectorXd newton;
  if (llt.info() == Eigen::Success) {
    newton = llt.solve(-g);
    bool inside = newton.allFinite();
    for (int i = 0; i < k && inside; ++i)
      inside = newton(i) >= lower(i) - 1e-12 && newton(i) <= upper(i) + 1e-12;
    if (inside) {
      if (stationary) *stationary = true;
      for (int i = 0; i < k; ++i) newton(i) = Clamp(newton(i), lower(i), upper(i));
      return newton;
    }
  }
  auto descend = [&](Eigen::VectorXd x) {
    for (int i = 0; i < k; ++i) x(i) = Clamp(x(i), lower(i), upper(i));
    for (int sweep = 0; sweep < 1000; ++sweep) {
      double change = 0.0;
      for (int i = 0; i < k; ++i) {
        // q along axis i: const + r t + h_ii t^2 / 2.
        const double r = g(i) + h.row(i).dot(x) - h(i, i) * x(i);
        double t;
        if (h(i, i) > 1e-14) {
          t = Clamp(-r / h(i, i), lower(i), upper(i));
        } else {
          auto f = [&](double v) { return r * v + 0.5 * h(i, i) * v * v; };
          t = f(lower(i)) < f(upper(i)) ? lower(i) : upper(i);
          if (f(x(i)) <= f(t)) t = x(i);
        }
        change = std::max(change, std::abs(t - x(i)));
        x(i) = t;
      }
      if (change < 1e-13) break;
    }
    return x;
  };
  std::vector<Eigen::VectorXd> starts = {start, Eigen::VectorXd::Zero(k)};
  if (newton.size() == k && newton.allFinite()) starts.push_back(newton);
  Eigen::VectorXd best;
  double best_value = std::numeric_limits<double>::infinity();
  for (const Eigen::VectorXd& x0 : starts) {
    const Eigen::VectorXd x = descend(x0);
    const double v = s.Value(x);
    if (v < best_value) {
      best_value = v;
      best = x;
    }
  }
  return best;
}

// ---------------------------------------------------------------- the loop

bool DoeOptions::IsValid(std::string* error) const {
  auto fail = [&](const std::string& e) {
    if (error) *error = e;
    return false;
  };
  if (!(log_half_width > 0) || !(linear_half_width > 0)) return fail("half widths must be > 0");
  if (center_points < 0 || ccd_center_points < 0) return fail("center points must be >= 0");
  if (!(alpha > 0 && alpha < 1)) return fail("alpha must be in (0, 1)");
  if (max_ccd_factors < 1 || max_ccd_factors > 10) return fail("max_ccd_factors must be 1..10");
  if (ccd_type == CcdType::kFaceCentred && ccd_center_points < 1)
    return fail("a face-centred CCD needs >= 1 centre point for its quadratic terms");
  if (!(min_improvement >= 0)) return fail("min_improvement must be >= 0");
  if (max_rounds < 1) return fail("max_rounds must be >= 1");
  if (threads < 1) return fail("threads must be >= 1");
  if (!std::isfinite(failure_penalty)) return fail("failure_penalty must be finite");
  if (first_ccd_factors.size() > 10) return fail("first_ccd_factors names more than 10 factors");
  if (first_ccd_center_points < 0) return fail("first_ccd_center_points must be >= 0");
  if (!first_ccd_factors.empty() && ccd_type == CcdType::kFaceCentred && first_ccd_center_points < 1)
    return fail("a face-centred CCD needs at least one centre point (first_ccd_center_points)");
  if (static_cast<int>(always_include.size()) > max_ccd_factors)
    return fail("always_include names more factors than max_ccd_factors");
  return true;
}

const char* ToString(DoeTermination t) {
  switch (t) {
    case DoeTermination::kConverged: return "converged";
    case DoeTermination::kMaxRounds: return "max_rounds";
    case DoeTermination::kFailed: return "failed";
  }
  return "?";
}

namespace {

// Evaluates design points, each distinct point once (the response is
// deterministic), in parallel.
class Evaluator {
 public:
  Evaluator(const DoeResponse& response, int threads, double penalty)
      : response_(response), threads_(threads), penalty_(penalty) {}

  // Responses of `points` (raw: NaN for failures) and their penalised values.
  void Run(const std::vector<std::vector<double>>& points, std::vector<double>* raw,
           std::vector<double>* penalised) {
    std::vector<int> todo;
    std::map<std::vector<double>, int> first;  // new points in this batch
    for (size_t i = 0; i < points.size(); ++i) {
      if (cache_.count(points[i]) || first.count(points[i])) {
        ++repeated_;
        continue;
      }
      first[points[i]] = static_cast<int>(i);
      todo.push_back(static_cast<int>(i));
    }
    std::vector<double> values(todo.size());
    ParallelFor(static_cast<int>(todo.size()), threads_, [&](int t) {
      double v;
      try {
        v = response_(points[todo[t]]);
      } catch (...) {
        v = std::numeric_limits<double>::quiet_NaN();
      }
      values[t] = std::isfinite(v) ? v : std::numeric_limits<double>::quiet_NaN();
    });
    for (size_t t = 0; t < todo.size(); ++t) {
      cache_[points[todo[t]]] = values[t];
      ++evaluations_;
      if (std::isnan(values[t])) ++failures_;
    }
    raw->resize(points.size());
    penalised->resize(points.size());
    for (size_t i = 0; i < points.size(); ++i) {
      (*raw)[i] = cache_.at(points[i]);
      (*penalised)[i] = std::isnan((*raw)[i]) ? penalty_ : (*raw)[i];
    }
  }

  long evaluations() const { return evaluations_; }
  long failures() const { return failures_; }
  long repeated() const { return repeated_; }

 private:
  const DoeResponse& response_;
  int threads_;
  double penalty_;
  std::map<std::vector<double>, double> cache_;
  long evaluations_ = 0, failures_ = 0, repeated_ = 0;
};

}  // namespace

DoeResult RunDoe(const DoeResponse& response, const DoeProblem& problem,
                 const DoeOptions& options) {
  const auto t0 = std::chrono::steady_clock::now();
  std::string error;
  if (!options.IsValid(&error)) throw std::invalid_argument("DoeOptions: " + error);
  const int n = static_cast<int>(problem.start.size());
  if (problem.lower.size() != problem.start.size() || problem.upper.size() != problem.start.size() ||
      problem.half_width.size() != problem.start.size() ||
      (!problem.names.empty() && problem.names.size() != problem.start.size()))
    throw std::invalid_argument("RunDoe: start, lower, upper, half_width (and names) must have one entry per unknown");
  if (n > 16)
    throw std::invalid_argument("RunDoe: " + std::to_string(n) +
                                " unknowns; the 32-run resolution IV screening takes at most 16");
  for (int i = 0; i < n; ++i) {
    if (!(problem.half_width[i] > 0))
      throw std::invalid_argument("RunDoe: half_width must be > 0");
    if (!(problem.start[i] >= problem.lower[i] && problem.start[i] <= problem.upper[i]))
      throw std::invalid_argument("RunDoe: the start of unknown " + std::to_string(i) +
                                  " is outside its bounds");
  }
  auto name = [&](int i) {
    return problem.names.empty() ? "u" + std::to_string(i) : problem.names[i];
  };
  auto indices_of = [&](const std::vector<std::string>& names, const char* what) {
    std::vector<int> out;
    for (const std::string& a : names) {
      int found = -1;
      for (int i = 0; i < n; ++i)
        if (name(i) == a) found = i;
      if (found < 0)
        throw std::invalid_argument(std::string("DoeOptions::") + what + ": no free unknown '" + a + "'");
      if (std::find(out.begin(), out.end(), found) == out.end()) out.push_back(found);
    }
    return out;
  };
  const std::vector<int> always = indices_of(options.always_include, "always_include");
  const std::vector<int> first_ccd = indices_of(options.first_ccd_factors, "first_ccd_factors");

  DoeResult result;
  result.initial_unknowns = result.final_unknowns = problem.start;
  Evaluator evaluator(response, options.threads, options.failure_penalty);
  auto finish = [&](DoeTermination t, const std::string& message) {
    result.termination = t;
    result.message = message;
    result.evaluations = evaluator.evaluations();
    result.failures = evaluator.failures();
    result.repeated = evaluator.repeated();
    result.wall_time = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return result;
  };

  std::vector<double> raw, pen;
  evaluator.Run({problem.start}, &raw, &pen);
  if (std::isnan(raw[0])) return finish(DoeTermination::kFailed, "the start could not be evaluated");
  result.initial_response = result.final_response = raw[0];
  if (options.progress) options.progress(0, "start", evaluator.evaluations(), raw[0]);
  if (n == 0) return finish(DoeTermination::kConverged, "no free unknowns");

  std::vector<double> center = problem.start;
  double f_center = raw[0];
  auto point = [&](const std::vector<int>& factors, const Eigen::RowVectorXd& coded) {
    std::vector<double> u = center;
    for (size_t j = 0; j < factors.size(); ++j) {
      const int f = factors[j];
      u[f] = Clamp(center[f] + coded(j) * problem.half_width[f], problem.lower[f], problem.upper[f]);
    }
    return u;
  };
  auto coded_of = [&](const std::vector<int>& factors, const std::vector<double>& u) {
    Eigen::RowVectorXd x(factors.size());
    for (size_t j = 0; j < factors.size(); ++j)
      x(j) = (u[factors[j]] - center[factors[j]]) / problem.half_width[factors[j]];
    return x;
  };
  std::vector<int> all(n);
  std::iota(all.begin(), all.end(), 0);
  const TwoLevelDesign screening = ScreeningDesign(n);
  std::string screening_name = screening.name;
  for (const std::string& g : screening.generators) screening_name += " " + g;
  screening_name += " + " + std::to_string(options.center_points) + " centre";

  for (int r = 1; r <= options.max_rounds; ++r) {
    DoeRound round;
    round.round = r;
    round.center = center;
    round.rms_before = f_center;
    const long evaluations_before = evaluator.evaluations(), failures_before = evaluator.failures();
    std::vector<double> best = center;
    double f_best = f_center;
    round.best_from = "centre";
    auto consider = [&](const std::vector<double>& u, double raw_value, const char* from) {
      if (!std::isnan(raw_value) && raw_value < f_best) {
        f_best = raw_value;
        best = u;
        round.best_from = from;
      }
    };

    // 1. Screening.
    std::vector<std::vector<double>> pts;
    for (int i = 0; i < screening.runs; ++i) pts.push_back(point(all, screening.matrix.row(i)));
    for (int i = 0; i < options.center_points; ++i) pts.push_back(center);
    evaluator.Run(pts, &raw, &pen);
    Eigen::MatrixXd xs(pts.size(), n);
    Eigen::VectorXd ys(pts.size());
    for (size_t i = 0; i < pts.size(); ++i) {
      xs.row(i) = coded_of(all, pts[i]);
      ys(i) = pen[i];
      consider(pts[i], raw[i], "screening");
    }
    const MainEffects me = FitMainEffects(xs, ys);
    round.screening_design = screening_name;
    round.screening_runs = static_cast<int>(pts.size());
    round.screening_dof = me.dof;
    for (int i = 0; i < n; ++i) {
      DoeEffect e;
      e.factor = i;
      e.name = name(i);
      e.coefficient = me.coefficients(i + 1);
      e.t = me.t(i + 1);
      e.p = me.p(i + 1);
      e.significant = me.ok && e.p < options.alpha;
      round.effects.push_back(e);
    }
    if (options.progress) options.progress(r, "screening", evaluator.evaluations(), f_best);

    // 2. Factor choice: most significant first.
    std::vector<int> ranked = all;
    std::stable_sort(ranked.begin(), ranked.end(), [&](int a, int b) {
      const double ka = me.ok ? std::abs(me.t(a + 1)) : std::abs(me.coefficients(a + 1));
      const double kb = me.ok ? std::abs(me.t(b + 1)) : std::abs(me.coefficients(b + 1));
      return ka > kb;
    });
    std::vector<int> chosen = always;
    bool any_significant = false;
    for (int f : ranked) {
      if (static_cast<int>(chosen.size()) >= options.max_ccd_factors) break;
      if (!round.effects[f].significant) continue;
      any_significant = true;
      if (std::find(chosen.begin(), chosen.end(), f) == chosen.end()) chosen.push_back(f);
    }
    if (!any_significant && static_cast<int>(chosen.size()) < options.max_ccd_factors)
      for (int f : ranked)
        if (std::find(chosen.begin(), chosen.end(), f) == chosen.end()) {
          chosen.push_back(f);
          break;
        }
    const bool first = r == 1 && !first_ccd.empty();
    if (first) chosen = first_ccd;
    round.ccd_factors = chosen;
    const int kc = static_cast<int>(chosen.size());

    // 3. Central composite design and its quadratic surface.
    double axial = 1.0;
    const int ccd_centres = first ? options.first_ccd_center_points : options.ccd_center_points;
    const Eigen::MatrixXd ccd = CentralCompositeDesign(kc, options.ccd_type, ccd_centres, &axial,
                                                       CcdFactorial::kResolutionV);
    const TwoLevelDesign cube = CcdFactorialDesign(kc);
    std::string cube_name = cube.name;
    for (const std::string& g : cube.generators) cube_name += " " + g;
    char buf[256];
    std::snprintf(buf, sizeof(buf), "%s CCD k=%d (alpha %.3g) on %s: %d + %d + %d",
                  options.ccd_type == CcdType::kFaceCentred ? "face-centred" : "rotatable", kc,
                  axial, cube_name.c_str(), cube.runs, 2 * kc, ccd_centres);
    round.ccd_design = buf;
    pts.clear();
    for (int i = 0; i < ccd.rows(); ++i) pts.push_back(point(chosen, ccd.row(i)));
    evaluator.Run(pts, &raw, &pen);
    round.ccd_runs = static_cast<int>(pts.size());
    Eigen::MatrixXd xq(pts.size(), kc);
    Eigen::VectorXd yq(pts.size());
    int best_ccd = -1;
    for (size_t i = 0; i < pts.size(); ++i) {
      xq.row(i) = coded_of(chosen, pts[i]);
      yq(i) = pen[i];
      consider(pts[i], raw[i], "ccd");
      if (!std::isnan(raw[i]) && (best_ccd < 0 || raw[i] < raw[best_ccd])) best_ccd = static_cast<int>(i);
    }
    if (options.progress) options.progress(r, "ccd", evaluator.evaluations(), f_best);

    // 4. The surface's minimum on the cube (within the bounds), simulated.
    QuadraticSurface surface;
    round.surface_ok = FitQuadraticSurface(xq, yq, &surface);
    if (round.surface_ok) {
      Eigen::VectorXd lo(kc), hi(kc);
      for (int j = 0; j < kc; ++j) {
        const int f = chosen[j];
        lo(j) = std::max(-1.0, (problem.lower[f] - center[f]) / problem.half_width[f]);
        hi(j) = std::min(1.0, (problem.upper[f] - center[f]) / problem.half_width[f]);
      }
      const Eigen::VectorXd start =
          best_ccd >= 0 ? Eigen::VectorXd(xq.row(best_ccd).transpose()) : Eigen::VectorXd::Zero(kc);
      const Eigen::VectorXd xopt =
          MinimizeQuadraticOnBox(surface, lo, hi, start, &round.stationary_point);
      round.predicted_rms = surface.Value(xopt);
      round.surface_optimum = point(chosen, xopt.transpose());
      evaluator.Run({round.surface_optimum}, &raw, &pen);
      round.optimum_rms = pen[0];
      consider(round.surface_optimum, raw[0], "optimum");
      if (options.progress) options.progress(r, "optimum", evaluator.evaluations(), f_best);
    }

    // 5. Recentre.
    round.best = best;
    round.rms_after = f_best;
    round.improvement = f_center > 0 ? (f_center - f_best) / f_center : 0.0;
    round.evaluations = evaluator.evaluations() - evaluations_before;
    round.failures = evaluator.failures() - failures_before;
    result.rounds.push_back(round);
    center = best;
    f_center = f_best;
    result.final_unknowns = center;
    result.final_response = f_center;
    if (round.improvement < options.min_improvement) {
      std::snprintf(buf, sizeof(buf), "round %d improved the response by %.2f %% (< %.2f %%)", r,
                    100.0 * round.improvement, 100.0 * options.min_improvement);
      return finish(DoeTermination::kConverged, buf);
    }
  }
  return finish(DoeTermination::kMaxRounds,
                std::to_string(options.max_rounds) + " rounds done, the last still improving");
}

DoeOptions DoeOptions::Thesis(bool thesis_first_round) {
  DoeOptions o;
  o.max_ccd_factors = 5;                // "4 significant terms ... and the damping ratio"
  o.always_include = {"damping_ratio"};
  if (thesis_first_round)
    o.first_ccd_factors = {"k_theta", "k_theta_r", "k_theta_z", "k_r", "k_rz",
                           "k_z",     "t_theta",   "t_r",       "t_z", "damping_ratio"};
  o.first_ccd_center_points = 7;        // 128 + 20 + 7 = the thesis's 155 runs
  return o;
}

DoeSummary RunThesisDoe(const SpecimenObjective& objective, const ParameterVector& start,
                        const DoeOptions& options) {
  const auto t0 = std::chrono::steady_clock::now();
  if (static_cast<int>(start.Idisp().size()) != objective.num_trials())
    throw std::invalid_argument("RunThesisDoe: the start has " + std::to_string(start.Idisp().size()) +
                                " iDisps for " + std::to_string(objective.num_trials()) + " trials");
  DoeProblem problem;
  problem.start = start.FreeUnknowns();
  problem.lower = start.LowerUnknowns();
  problem.upper = start.UpperUnknowns();
  for (int i : start.free_indices()) {
    const ParameterSpec& s = start.specs()[i];
    problem.half_width.push_back(s.log_scaled ? options.log_half_width : options.linear_half_width);
    problem.names.push_back(s.name);
  }
  const int m = objective.num_residuals();
  const DoeResponse rms = [&](const std::vector<double>& u) {
    ParameterVector p = start;
    p.SetFreeUnknowns(u.data());
    std::vector<double> r(m);
    if (!objective.Evaluate(p.Tissue(), p.Idisp(), r.data(), nullptr))
      return std::numeric_limits<double>::quiet_NaN();
    double s = 0.0;
    for (double v : r) s += v * v;
    return std::sqrt(s / std::max(1, m));
  };
  const long simulations_before = objective.simulations();
  const DoeResult r = RunDoe(rms, problem, options);
  DoeSummary summary(start);
  summary.termination = r.termination;
  summary.message = r.message;
  summary.final_parameters.SetFreeUnknowns(r.final_unknowns.data());
  summary.initial_rms = r.initial_response;
  summary.final_rms = r.final_response;
  summary.simulations = objective.simulations() - simulations_before;
  summary.evaluations = r.evaluations;
  summary.failures = r.failures;
  summary.rounds = r.rounds;
  summary.wall_time = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return summary;
}

}  // namespace tessera
