// `tessera calibrate` as a batch (issue 4):
//  - killed with SIGKILL in the middle ("kill -9 in the middle loses no
//    finished fit"): the specimen that had finished keeps complete,
//    parseable results, the one being fitted leaves no fit.json (its marker
//    of a finished specimen, written last), and a rerun skips the first,
//    fits the second, tabulates both and removes the temporaries a writer
//    killed mid-write leaves;
//  - its progress ("specimen i of N, iteration, cost, elapsed" on a
//    terminal, plain log lines otherwise): one line rewritten in place on a
//    terminal, plain lines without escape codes into a pipe.
#include <cerrno>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <pty.h>
#include <sys/wait.h>
#include <unistd.h>
#include <yaml-cpp/yaml.h>

#include "io/atomic_file.h"
#include "io/specimen_yaml.h"
#include "io/synthesize.h"

namespace tessera {
namespace fs = std::filesystem;
namespace {

std::string ReadAll(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

// In a forked child: replaces it with `tessera args...` (exit 127 if that fails).
[[noreturn]] void ExecTessera(const std::vector<std::string>& args) {
  std::string cli = TESSERA_CLI;
  std::vector<char*> argv;
  argv.push_back(cli.data());
  for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  ::execv(cli.c_str(), argv.data());
  ::_exit(127);
}

// Runs `tessera args...` with its stdout and stderr (the batch's log lines)
// on a pipe;
// reads it line by line until `until` appears in a line (then SIGKILLs the
// program) or the program ends. Returns the raw wait status; *log gets what
// was read.
int RunUntilLine(const std::vector<std::string>& args, const std::string& until, std::string* log,
                 bool* killed) {
  int fd[2];
  if (::pipe(fd) != 0) return -1;
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::dup2(fd[1], 1);
    ::dup2(fd[1], 2);
    ::close(fd[0]);
    ::close(fd[1]);
    ExecTessera(args);
  }
  ::close(fd[1]);
  *killed = false;
  std::string line;
  char c;
  while (::read(fd[0], &c, 1) == 1) {
    log->push_back(c);
    if (c != '\n') {
      line.push_back(c);
      continue;
    }
    if (!until.empty() && line.find(until) != std::string::npos) {
      ::kill(pid, SIGKILL);
      *killed = true;
      break;
    }
    line.clear();
  }
  ::close(fd[0]);
  int status = 0;
  ::waitpid(pid, &status, 0);
  return status;
}

class CalibrateCommandTest : public ::testing::Test {
 protected:
  void SetUp() override {
    root_ = fs::temp_directory_path() / ("tessera_interruption_test." + std::to_string(::getpid()));
    fs::remove_all(root_);
    fs::create_directories(root_);
    // Two specimens: "quick" (a 1 s sine) is fitted first and finishes in a
    // fraction of a second; "slow" (a 4 s sine, three free parameters) is
    // still being fitted when its first iteration's log line arrives.
    auto base = [&](const std::string& name, double duration_s) {
      std::ofstream(root_ / (name + "-base.yaml"))
          << "schema_version: 1\nspecimen: " << name
          << "\nknee: T\nside: lateral\ngeometry:\n  parametric: {}\nsegmentation:\n"
             "  cell_angle_deg: 30\ntrials:\n  - name: "
          << name << "-sine\n    role: fit\n    load: {shape: sine, frequency_Hz: 0.5, "
                     "force_min_N: 4, force_max_N: 30, duration_s: "
          << duration_s << "}\n";
      std::ofstream(root_ / (name + ".truth.yaml"))
          << "schema_version: 1\ntruth: " << name << "\nspecimen: " << name
          << "-base.yaml\nparameter_set: initial\nseed: 5\n";
      ASSERT_TRUE(Synthesize(LoadTruthYaml((root_ / (name + ".truth.yaml")).string()),
                             (root_ / "s").string())
                      .ok);
    };
    base("quick", 1.0);
    base("slow", 4.0);
    args_ = {"calibrate", (root_ / "s" / "quick.yaml").string(), (root_ / "s" / "slow.yaml").string(),
             "--out", (root_ / "out").string(), "--jobs", "1", "--threads", "1", "--rest", "1",
             "--max-iterations", "2", "--extra-starts", "0", "--confirming-starts", "1",
             "--freeze", "k_theta_r,k_theta_z,k_r,k_rz,k_z,t_theta,t_r,toe_half_length,damping_ratio"};
  }
  void TearDown() override { fs::remove_all(root_); }
  fs::path root_;
  std::vector<std::string> args_;
};

TEST_F(CalibrateCommandTest, KillNineLosesNoFinishedFitAndTheRerunResumes) {
  std::string log;
  bool killed = false;
  // Batch lines read "[i/N] <specimen> start s iteration k ...": kill on the
  // slow specimen's first iteration, i.e. after quick's fit.json was written
  // (specimens run in order with --jobs 1) and before slow's can be.
  const int status = RunUntilLine(args_, "[2/2] slow start 1 iteration 1 ", &log, &killed);
  ASSERT_TRUE(killed) << "the batch ended before the slow fit's first iteration:\n" << log;
  ASSERT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL) << log;

  const fs::path out = root_ / "out";
  // The finished fit is whole: every file of it, fit.json parseable YAML
  // (JSON is YAML) with its final cost; no temporary file anywhere.
  for (const char* f : {"fit.json", "table_column.tsv", "optimized_set.yaml", "history.tsv"})
    EXPECT_TRUE(fs::exists(out / "quick" / f)) << f;
  const std::string quick_fit = ReadAll(out / "quick" / "fit.json");
  const YAML::Node json = YAML::Load(quick_fit);
  EXPECT_EQ(json["specimen"].as<std::string>(), "quick");
  EXPECT_GE(json["final_cost_mm2"].as<double>(), 0.0);
  // The interrupted fit has no fit.json, so it counts as not finished.
  EXPECT_FALSE(fs::exists(out / "slow" / "fit.json"));
  for (const auto& e : fs::recursive_directory_iterator(out))
    EXPECT_EQ(e.path().filename().string().find(".tmp."), std::string::npos) << e.path();

  // A kill in the middle of a write leaves that write's temporary behind
  // (the final name is never partial): plant two, as a dead writer would
  // have left them, for the rerun to clear.
  const pid_t dead = ::fork();
  if (dead == 0) ::_exit(0);
  ::waitpid(dead, nullptr, 0);
  auto orphan = [&](const fs::path& final_path) {
    std::string p = AtomicTemporaryPath(final_path.string());
    p = p.substr(0, p.rfind('.') + 1) + std::to_string(dead);
    std::ofstream(p) << "{\"partial";
    return p;
  };
  fs::create_directories(out / "slow");
  const std::string orphans[] = {orphan(out / "slow" / "fit.json"), orphan(out / "summary.md")};

  // The rerun skips quick (its fit.json untouched, byte for byte) and fits slow.
  std::string log2;
  const int status2 = RunUntilLine(args_, "", &log2, &killed);
  ASSERT_TRUE(WIFEXITED(status2)) << log2;
  EXPECT_EQ(WEXITSTATUS(status2), 0) << log2;
  EXPECT_NE(log2.find("quick: fit.json exists, skipped"), std::string::npos) << log2;
  EXPECT_NE(log2.find("calibrate: 1 fitted, 1 skipped, 0 failed"), std::string::npos) << log2;
  // Into a pipe, progress comes as plain lines: no terminal escape codes.
  EXPECT_EQ(log2.find('\033'), std::string::npos) << log2;
  EXPECT_NE(log2.find("[2/2] slow start 1 iteration 1 cost "), std::string::npos) << log2;
  EXPECT_EQ(ReadAll(out / "quick" / "fit.json"), quick_fit);
  EXPECT_TRUE(fs::exists(out / "slow" / "fit.json")) << log2;
  for (const std::string& p : orphans) EXPECT_FALSE(fs::exists(p)) << p;
  // The table covers both specimens.
  const std::string table = ReadAll(out / "summary.csv");
  EXPECT_NE(table.find("quick"), std::string::npos) << table;
  EXPECT_NE(table.find("slow"), std::string::npos) << table;
}

// Runs `tessera args...` on a pseudo-terminal (isatty is true for it) and
// returns everything it wrote there; *opened false when the machine has no
// pseudo-terminal to give (a sandbox without /dev/ptmx).
std::string RunOnTerminal(const std::vector<std::string>& args, int* status, bool* opened) {
  int master = -1;
  const pid_t pid = ::forkpty(&master, nullptr, nullptr, nullptr);
  *opened = pid >= 0;
  if (pid == 0) {
    ExecTessera(args);
  }
  std::string out;
  if (pid < 0) return out;
  char buf[4096];
  ssize_t n;
  // Linux ends the master's reads with EIO once the child has closed the terminal.
  while ((n = ::read(master, buf, sizeof(buf))) > 0) out.append(buf, static_cast<size_t>(n));
  ::close(master);
  ::waitpid(pid, status, 0);
  return out;
}

TEST_F(CalibrateCommandTest, OnATerminalProgressIsOneLineRewrittenInPlace) {
  std::vector<std::string> args = args_;
  args.erase(args.begin() + 2);  // quick only
  ASSERT_EQ(args[1], (root_ / "s" / "quick.yaml").string());
  int status = 0;
  bool opened = false;
  const std::string out = RunOnTerminal(args, &status, &opened);
  if (!opened) GTEST_SKIP() << "no pseudo-terminal on this machine: " << std::strerror(errno);
  ASSERT_TRUE(WIFEXITED(status)) << out;
  EXPECT_EQ(WEXITSTATUS(status), 0) << out;
  // Each progress line returns to the line's start and clears it ("\r",
  // ESC [K) instead of starting a new line; the line that reports the
  // finished fit stays.
  EXPECT_NE(out.find("\r\033[K[1/1] quick start 1 iteration 1 cost "), std::string::npos) << out;
  const size_t done = out.find("[1/1] quick: ");
  ASSERT_NE(done, std::string::npos) << out;
  EXPECT_NE(out.find('\n', done), std::string::npos) << out;
  EXPECT_LT(out.find("iteration 1 cost"), done) << out;
  EXPECT_NE(out.find("calibrate: 1 fitted, 0 skipped, 0 failed"), std::string::npos) << out;
}

TEST_F(CalibrateCommandTest, FreezeBoundsReachesTheFitAndItsJson) {
  // --freeze-bounds on reaches FitOptions (fit.json says so); by default off.
  std::vector<std::string> args = args_;
  args.erase(args.begin() + 2);  // quick only
  for (const bool on : {false, true}) {
    std::vector<std::string> a = args;
    if (on) {
      a.push_back("--freeze-bounds");
      a.push_back("on");
    }
    a.push_back("--force");
    std::string log;
    bool killed = false;
    const int status = RunUntilLine(a, "", &log, &killed);
    ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << log;
    const std::string json = ReadAll(root_ / "out" / "quick" / "fit.json");
    EXPECT_NE(json.find(std::string("\"freeze_bound_columns\": ") + (on ? "true" : "false")),
              std::string::npos)
        << json;
  }
}

TEST_F(CalibrateCommandTest, TheOptionsGivenReachFitJson) {
  // fit.json's "options" holds what the command line set, beside the
  // defaults of the others (one run: a quick fit, 2 s).
  std::vector<std::string> a = args_;
  a.erase(a.begin() + 2);  // quick only
  for (const char* option : {"--multistart-spread", "1.25", "--seed", "9", "--max-iterations", "7",
                             "--restarts", "0", "--tolerance-autocorrelation", "off", "--force"})
    a.push_back(option);
  std::string log;
  bool killed = false;
  const int status = RunUntilLine(a, "", &log, &killed);
  ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << log;
  const std::string json = ReadAll(root_ / "out" / "quick" / "fit.json");
  const size_t at = json.find("\"options\": {");
  ASSERT_NE(at, std::string::npos) << json;
  const std::string options = json.substr(at);
  for (const char* expected : {"\"multistart_spread\": 1.25", "\"seed\": 9", "\"max_iterations\": 7",
                               "\"restarts\": 0", "\"multistart_from\": \"initial\"",
                               "\"function_tolerance\": 0.0001", "\"time_step_s\": 0.02",
                               "\"function_tolerance_autocorrelation\": false"})
    EXPECT_NE(options.find(expected), std::string::npos) << expected << " in " << options;
}

TEST_F(CalibrateCommandTest, OptionsFromAFitJsonRerunTheFitAsItWas) {
  // A fit with options away from their defaults, then a rerun that gives
  // only the specimen, a new folder and --options-from the first fit.json:
  // the same options, simulations and cost. Then the same with one option
  // given beside it, which changes that one.
  std::vector<std::string> a = args_;
  a.erase(a.begin() + 2);  // quick only
  for (const char* option : {"--multistart", "2", "--multistart-spread", "0.3", "--seed", "11", "--force"})
    a.push_back(option);
  std::string log;
  bool killed = false;
  int status = RunUntilLine(a, "", &log, &killed);
  ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << log;
  const fs::path first = root_ / "out" / "quick" / "fit.json";
  const std::string json = ReadAll(first);
  // The value of `key` (the text after "key": up to the line's end).
  auto value = [](const std::string& text, const std::string& key) {
    const size_t at = text.find("\"" + key + "\": ");
    if (at == std::string::npos) return std::string("(none)");
    const size_t from = at + key.size() + 4;
    return text.substr(from, text.find('\n', from) - from);
  };
  auto options = [](const std::string& text) { return text.substr(text.find("\"options\": {")); };
  const std::vector<std::string> rerun = {"calibrate", (root_ / "s" / "quick.yaml").string(), "--out",
                                          (root_ / "rerun").string(), "--threads", "1", "--options-from",
                                          first.string()};
  status = RunUntilLine(rerun, "", &log, &killed);
  ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << log;
  const std::string again = ReadAll(root_ / "rerun" / "quick" / "fit.json");
  EXPECT_EQ(value(json, "simulations"), value(again, "simulations"));
  EXPECT_EQ(value(json, "final_cost_mm2"), value(again, "final_cost_mm2"));
  EXPECT_EQ(options(json).substr(0, options(json).find("\n  }")),
            options(again).substr(0, options(again).find("\n  }")));
  EXPECT_EQ(value(options(again), "multistart_spread"), "0.3,");
  std::vector<std::string> changed = rerun;
  changed[3] = (root_ / "changed").string();
  changed.insert(changed.begin() + 2, {"--seed", "12"});  // before --options-from: still wins
  status = RunUntilLine(changed, "", &log, &killed);
  ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << log;
  const std::string other = ReadAll(root_ / "changed" / "quick" / "fit.json");
  EXPECT_EQ(value(options(other), "seed"), "12,");
  EXPECT_EQ(value(options(other), "multistart"), "2,");
  // A file without options is bad input.
  changed = rerun;
  changed.back() = (root_ / "s" / "quick.yaml").string();
  status = RunUntilLine(changed, "", &log, &killed);
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 2) << log;
}

}  // namespace
}  // namespace tessera
