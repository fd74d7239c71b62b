// libFuzzer target for the report's readers (io/results_report.h).
//
// Contract under test: for ANY byte string read as one of the files
// `tessera report` reads, the report either comes out or throws
// ReportInputError (documented) -- or, at worst, another std::exception
// subclass. It must never crash, hang, leak, or trip AddressSanitizer /
// UndefinedBehaviorSanitizer. The first byte picks what the rest is:
//   0: a trial CSV (ParseTrialCurvesCsv, then its figure, TrialFigureSvg);
//   1: a fit.json, in a results folder with a valid history.tsv and curves
//      (WriteResultsReport, the whole report written to a scratch folder);
//   2: a history.tsv beside a valid fit.json (the same);
//   3: an indentation run's JSON beside a valid CSV (the same);
//   4: an indentation run's CSV beside a valid JSON (the same).
//
// Strict mode (TESSERA_FUZZ_STRICT=1) additionally aborts on any other
// exception than ReportInputError or std::bad_alloc, and when a figure
// holds "nan" or "inf" (svg_plot.h: no non-finite number reaches a file;
// the figures' fixed texts contain neither; in modes 1-4 the titles hold
// only the scratch folder's fixed names).
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <sstream>
#include <string>
#include <unistd.h>

#include "fuzz/fuzz_contract.h"
#include "io/results_report.h"

namespace {

namespace fs = std::filesystem;

constexpr const char* kTarget = "fuzz_results_report";

const char kFitJson[] =
    "{\"termination\": \"converged\", \"seed\": 1, \"parameters\": [{\"name\": \"k_theta\", \"unit\": "
    "\"N/mm\", \"initial\": 1, \"optimized\": 2}], \"trials\": [{\"trial\": \"t\", \"role\": \"fit\", "
    "\"ok\": true, \"rmse_mm\": 0.002}], \"k_theta_t_z_profile\": {\"k_theta_factor\": [0.5, 1], "
    "\"cost_mm2\": [1, 0.01]}}\n";
const char kHistory[] = "start\titeration\taccepted\tcost_mm2\tsimulations\n1\t0\t1\t5\t14\n1\t1\t1\t0.1\t28\n";
const char kCurves[] =
    "# synthetic: true\ntime_s,force_N,displacement_mm,measured_displacement_mm,residual_mm\n"
    "0,4,0.8,0.81,-0.01\n0.01,5,0.9,0.9,0\n";
const char kTrialJson[] = "{\"trial\": \"t\", \"status\": \"completed\", \"synthetic\": true}\n";
const char kIndentCsv[] = "time_s,force_N,depth_mm,reaction_N,contacts\n0,0,0,0,0\n0.01,1,0.1,1,3\n";
const char kIndentJson[] =
    "{\"site\": \"s\", \"trial\": \"ramp\", \"status\": \"completed\", \"moduli\": {\"thesis\": "
    "{\"load_N\": 1, \"depth_mm\": 0.1}}}\n";

void Write(const fs::path& p, const std::string& text) {
  fs::create_directories(p.parent_path());
  std::ofstream(p, std::ios::binary) << text;
}

void Touch(const tessera::ReportInputError& e) {
  volatile std::size_t sink = std::string(e.what()).size();
  (void)sink;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  const int mode = data[0] % 5;
  const std::string text(reinterpret_cast<const char*>(data) + 1, size - 1);
  if (mode == 0) {
    std::istringstream in(text);
    tessera::fuzz::WithinContract<tessera::ReportInputError>(
        kTarget,
        [&] {
          const tessera::TrialCurves c = tessera::ParseTrialCurvesCsv(in, "fuzz.csv");
          const std::string svg = tessera::TrialFigureSvg(c, "fuzz");
          if (tessera::fuzz::Strict() &&
              (svg.find("nan") != std::string::npos || svg.find("inf") != std::string::npos))
            tessera::fuzz::Violation(kTarget, "a non-finite number in the figure");
        },
        Touch);
    return 0;
  }
  // A results folder of one fit (or one indentation site) in a scratch
  // folder of this process, replaced for every input and removed at exit.
  static const fs::path root = [] {
    const fs::path r = fs::temp_directory_path() / ("tessera_fuzz_report." + std::to_string(::getpid()));
    std::atexit([] {
      std::error_code ec;
      fs::remove_all(fs::temp_directory_path() / ("tessera_fuzz_report." + std::to_string(::getpid())), ec);
    });
    return r;
  }();
  fs::remove_all(root);
  if (mode == 3 || mode == 4) {
    // The site is found by its trial's JSON naming one: a JSON that does
    // not makes "nothing to report", the documented error.
    Write(root / "results" / "s" / "ramp.csv", mode == 4 ? text : std::string(kIndentCsv));
    Write(root / "results" / "s" / "ramp.json", mode == 3 ? text : std::string(kIndentJson));
  } else {
    Write(root / "results" / "f" / "fit.json", mode == 1 ? text : std::string(kFitJson));
    Write(root / "results" / "f" / "history.tsv", mode == 2 ? text : std::string(kHistory));
    Write(root / "results" / "f" / "trials" / "t.csv", kCurves);
    Write(root / "results" / "f" / "trials" / "t.json", kTrialJson);
  }
  tessera::ReportOptions o;
  o.results_dir = (root / "results").string();
  o.out_dir = (root / "report").string();
  tessera::fuzz::WithinContract<tessera::ReportInputError>(
      kTarget,
      [&] {
        tessera::WriteResultsReport(o);
        if (!tessera::fuzz::Strict()) return;
        // Every figure written (fixed texts hold neither word).
        for (const auto& e : fs::recursive_directory_iterator(root / "report")) {
          if (e.path().extension() != ".svg") continue;
          std::ifstream in(e.path());
          const std::string svg((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
          if (svg.find("nan") != std::string::npos || svg.find("inf") != std::string::npos)
            tessera::fuzz::Violation(kTarget, "a non-finite number in a figure");
        }
      },
      Touch);
  return 0;
}
