#pragma once
// The four specimens the thesis modelled (Table 2), as the benchmarks' default
// input: their hand-written base files (optimized sets, command profiles).
#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

inline std::vector<std::string> ModelledSpecimenFiles() {
  std::vector<std::string> files;
  for (const char* name : {"11L-medial-wide", "2R-lateral-wide", "2R-lateral-narrow",
                           "14L-lateral-narrow"})
    files.push_back(std::string(TESSERA_SOURCE_DIR) + "/specimens/base/" + name + ".yaml");
  return files;
}

// RMS and largest |a - b| over the samples both curves have (their unit).
struct CurveDifference {
  double rms = 0.0, max = 0.0;
};
inline CurveDifference DifferenceOf(const std::vector<double>& a, const std::vector<double>& b) {
  CurveDifference d;
  const size_t n = std::min(a.size(), b.size());
  for (size_t i = 0; i < n; ++i) {
    const double e = a[i] - b[i];
    d.rms += e * e;
    d.max = std::max(d.max, std::abs(e));
  }
  if (n > 0) d.rms = std::sqrt(d.rms / n);
  return d;
}
