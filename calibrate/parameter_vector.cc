#include "calibrate/parameter_vector.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "engine/units.h"

namespace tessera {
namespace {

// Thesis units per SI for the 11 tissue parameters, in Names() order.
const char* kUnits[FieldElementParameters::kCount] = {
    "N/mm", "N/mm", "N/mm", "N/mm", "N/mm", "N/mm", "N*mm/deg", "N*mm/deg", "N*mm/deg", "mm", "s"};

double ThesisPerSi(int i) {
  using namespace units;
  if (i < 6) return 1.0 / kNewtonPerMetrePerNewtonPerMillimetre;
  if (i < 9) return 1.0 / kNewtonMetrePerRadianPerNewtonMillimetrePerDegree;
  if (i == 9) return 1e3;  // mm per m
  return 1.0;              // s
}

}  // namespace

const char* ThesisUnit(int i) {
  if (i < 0 || i >= FieldElementParameters::kCount) throw std::out_of_range("ThesisUnit: no parameter " + std::to_string(i));
  return kUnits[i];
}

double ThesisUnitsPerSi(int i) {
  if (i < 0 || i >= FieldElementParameters::kCount)
    throw std::out_of_range("ThesisUnitsPerSi: no parameter " + std::to_string(i));
  return ThesisPerSi(i);
}

ParameterVector::ParameterVector(const ParameterSet& start, const std::vector<std::string>& trials,
                                 const std::vector<std::string>& frozen,
                                 const ParameterBounds& b) {
  const auto a = start.tissue.ToArray();
  const auto& names = FieldElementParameters::Names();
  for (int i = 0; i < FieldElementParameters::kCount; ++i) {
    ParameterSpec s;
    s.name = names[i];
    s.unit = kUnits[i];
    s.value = a[i] * ThesisPerSi(i);
    if (i < 9) {
      s.lower = s.value / b.stiffness_factor_below;
      s.upper = s.value * b.stiffness_factor_above;
    } else if (i == 9) {
      s.lower = b.toe_min;
      s.upper = b.toe_max;
    } else {
      s.lower = b.damping_ratio_min;
      s.upper = b.damping_ratio_max;
    }
    specs_.push_back(s);
  }
  for (const std::string& t : trials) {
    ParameterSpec s;
    s.name = "initial_displacement:" + t;
    s.unit = "mm";
    s.value = units::MToMm(start.initial_displacement);
    s.lower = b.idisp_min;
    s.upper = b.idisp_max;
    s.log_scaled = false;
    specs_.push_back(s);
  }
  for (const std::string& f : frozen) {
    bool found = false;
    for (ParameterSpec& s : specs_) {
      if (s.name == f || (f == "initial_displacement" && s.name.rfind("initial_displacement:", 0) == 0)) {
        s.frozen = true;
        found = true;
      }
    }
    if (!found) throw std::invalid_argument("unknown parameter to freeze: '" + f + "'");
  }
  for (size_t i = 0; i < specs_.size(); ++i) {
    ParameterSpec& s = specs_[i];
    if (!(s.value >= s.lower && s.value <= s.upper))
      throw std::invalid_argument("start value of '" + s.name + "' (" + std::to_string(s.value) +
                                  " " + s.unit + ") is outside its bounds");
    if (!s.frozen) free_.push_back(static_cast<int>(i));
  }
}

int ParameterVector::num_free() const { return static_cast<int>(free_.size()); }

double ParameterVector::ToUnknown(const ParameterSpec& s, double v) const {
  return s.log_scaled ? std::log(v) : v;
}

double ParameterVector::FromUnknown(const ParameterSpec& s, double u) const {
  return s.log_scaled ? std::exp(u) : u;
}

std::vector<double> ParameterVector::FreeUnknowns() const {
  std::vector<double> u;
  for (int i : free_) u.push_back(ToUnknown(specs_[i], specs_[i].value));
  return u;
}

std::vector<double> ParameterVector::LowerUnknowns() const {
  std::vector<double> u;
  for (int i : free_) u.push_back(ToUnknown(specs_[i], specs_[i].lower));
  return u;
}

std::vector<double> ParameterVector::UpperUnknowns() const {
  std::vector<double> u;
  for (int i : free_) u.push_back(ToUnknown(specs_[i], specs_[i].upper));
  return u;
}

void ParameterVector::SetFreeUnknowns(const double* u) {
  for (size_t k = 0; k < free_.size(); ++k) {
    ParameterSpec& s = specs_[free_[k]];
    s.value = std::clamp(FromUnknown(s, u[k]), s.lower, s.upper);
  }
}

FieldElementParameters ParameterVector::Tissue() const {
  std::array<double, FieldElementParameters::kCount> a;
  for (int i = 0; i < FieldElementParameters::kCount; ++i) a[i] = specs_[i].value / ThesisPerSi(i);
  return FieldElementParameters::FromArray(a);
}

std::vector<double> ParameterVector::Idisp() const {
  std::vector<double> v;
  for (size_t i = FieldElementParameters::kCount; i < specs_.size(); ++i)
    v.push_back(units::MmToM(specs_[i].value));
  return v;
}

FieldElementParameters ParameterVector::TissueRate(int k) const {
  const int i = free_.at(k);
  std::array<double, FieldElementParameters::kCount> a{};
  if (i < FieldElementParameters::kCount) {
    const ParameterSpec& s = specs_[i];
    a[i] = (s.log_scaled ? s.value : 1.0) / ThesisPerSi(i);
  }
  return FieldElementParameters::FromArray(a);
}

std::vector<double> ParameterVector::IdispRate(int k) const {
  const int i = free_.at(k);
  std::vector<double> v(specs_.size() - FieldElementParameters::kCount, 0.0);
  if (i >= FieldElementParameters::kCount) {
    const ParameterSpec& s = specs_[i];
    v[i - FieldElementParameters::kCount] = units::MmToM(s.log_scaled ? s.value : 1.0);
  }
  return v;
}

ParameterSet ParameterVector::AsParameterSet(int trial) const {
  ParameterSet p;
  p.tissue = Tissue();
  p.initial_displacement = Idisp().at(trial);
  return p;
}

ParameterVector ParameterVector::IdispsOnly() const {
  ParameterVector v = *this;
  v.free_.clear();
  for (int i : free_) {
    if (i < FieldElementParameters::kCount) v.specs_[i].frozen = true;
    else v.free_.push_back(i);
  }
  return v;
}

ParameterVector ParameterVector::TissueOnly() const {
  ParameterVector v = *this;
  v.free_.clear();
  for (int i : free_) {
    if (i >= FieldElementParameters::kCount) v.specs_[i].frozen = true;
    else v.free_.push_back(i);
  }
  return v;
}

void ParameterVector::SetValue(const std::string& name, double value) {
  for (ParameterSpec& s : specs_) {
    if (s.name != name) continue;
    if (!(value >= s.lower && value <= s.upper))
      throw std::invalid_argument("value of '" + name + "' (" + std::to_string(value) + " " + s.unit +
                                  ") outside its bounds [" + std::to_string(s.lower) + ", " +
                                  std::to_string(s.upper) + "]");
    s.value = value;
    return;
  }
  throw std::invalid_argument("unknown parameter '" + name + "'");
}

bool ParameterVector::HasFreeIdisp() const {
  for (int i : free_)
    if (i >= FieldElementParameters::kCount) return true;
  return false;
}

}  // namespace tessera
