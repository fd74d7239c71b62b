// Compares a calibration batch's results with stored golden results
// (tests/golden/calibration/<specimen>/fit.json), for the `nightly` ctest
// label. Tolerances (stated here, applied per specimen):
//  - termination must not be "failed";
//  - every fitted trial's RMSE within max(10 %, 0.5 um) of the golden one;
//  - every optimized parameter the golden report calls determined within
//    max(10 %, its golden 95 % half-interval) of the golden value; iDisp
//    within 0.02 mm. Parameters undetermined for a local reason move freely
//    along their valley (those undetermined only by the validation check
//    are compared).
// Usage: tessera_golden_compare RESULTS_DIR GOLDEN_DIR
// Exit: 0 all match, 1 a mismatch (each printed), 2 bad arguments or files.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <set>
#include <sstream>
#include <string>

#include <yaml-cpp/yaml.h>

namespace fs = std::filesystem;

int main(int argc, char** argv) {
  if (argc != 3) {
    std::fprintf(stderr, "usage: %s RESULTS_DIR GOLDEN_DIR\n", argv[0]);
    return 2;
  }
  int mismatches = 0, compared = 0;
  for (const auto& entry : fs::directory_iterator(argv[2])) {
    const fs::path golden_file = entry.path() / "fit.json";
    if (!fs::exists(golden_file)) continue;
    const std::string name = entry.path().filename().string();
    const fs::path result_file = fs::path(argv[1]) / name / "fit.json";
    auto fail = [&](const std::string& what) {
      std::printf("MISMATCH %s: %s\n", name.c_str(), what.c_str());
      ++mismatches;
    };
    if (!fs::exists(result_file)) {
      fail("no fit.json in the results");
      continue;
    }
    YAML::Node g, r;
    try {
      g = YAML::LoadFile(golden_file.string());  // JSON is YAML
      r = YAML::LoadFile(result_file.string());
    } catch (const YAML::Exception& e) {
      std::fprintf(stderr, "%s: %s\n", name.c_str(), e.what());
      return 2;
    }
    ++compared;
    if (r["termination"].as<std::string>() == "failed") fail("termination failed");
    const YAML::Node gt = g["trials"], rt = r["trials"];
    for (size_t i = 0; i < gt.size() && i < rt.size(); ++i) {
      if (gt[i]["role"].as<std::string>() != "fit") continue;
      const double a = gt[i]["rmse_mm"].as<double>(), b = rt[i]["rmse_mm"].as<double>();
      if (std::abs(a - b) > std::max(0.10 * a, 0.0005))
        fail(gt[i]["trial"].as<std::string>() + " RMSE " + std::to_string(b) + " mm, golden " +
             std::to_string(a) + " mm");
    }
    // Exempt: parameters the golden report calls undetermined for a local
    // reason (flat, correlated, wide, near-optimal spread, nonlinear). One undetermined
    // only because the fit may be one of several minima ("validation": the
    // validation check failed; "unconfirmed": too few near-optimal starts)
    // or because it ended on a bound ("at bound") still has to come back to
    // the same value: the batch is deterministic.
    std::set<std::string> undetermined;
    const YAML::Node reasons = g["identifiability"]["undetermined_reasons"];
    for (const YAML::Node& u : g["identifiability"]["undetermined"]) {
      const std::string p = u.as<std::string>();
      bool local = !reasons || !reasons[p];
      if (!local) {
        std::stringstream list(reasons[p].as<std::string>());
        for (std::string why; std::getline(list, why, ',');) {
          while (!why.empty() && why.front() == ' ') why.erase(0, 1);
          if (why != "validation" && why != "unconfirmed" && why != "at bound") local = true;
        }
      }
      if (local) undetermined.insert(p);
    }
    const YAML::Node gp = g["parameters"], rp = r["parameters"];
    for (size_t i = 0; i < gp.size() && i < rp.size(); ++i) {
      const std::string p = gp[i]["name"].as<std::string>();
      if (gp[i]["frozen"].as<bool>() || undetermined.count(p)) continue;
      const double a = gp[i]["optimized"].as<double>(), b = rp[i]["optimized"].as<double>();
      double tol;
      if (p.rfind("initial_displacement", 0) == 0) {
        tol = 0.02;  // mm
      } else {
        tol = 0.10 * std::abs(a);
        if (gp[i]["ci95_high"].IsScalar() && gp[i]["ci95_low"].IsScalar())
          tol = std::max(tol, 0.5 * (gp[i]["ci95_high"].as<double>() - gp[i]["ci95_low"].as<double>()));
      }
      if (std::abs(a - b) > tol)
        fail(p + " = " + std::to_string(b) + ", golden " + std::to_string(a) + " (tolerance " +
             std::to_string(tol) + ")");
    }
  }
  std::printf("compared %d specimen(s), %d mismatch(es)\n", compared, mismatches);
  if (compared == 0) {
    std::fprintf(stderr, "no golden results in %s\n", argv[2]);
    return 2;
  }
  return mismatches ? 1 : 0;
}
