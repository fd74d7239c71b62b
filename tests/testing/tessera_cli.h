#pragma once
// Runs the tessera program (TESSERA_CLI) with a command line, its stdout and
// stderr together, for the command-line tests, and reads the files it
// wrote. Header-only.
#include <sys/wait.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

namespace tessera::testing {

struct CliRun {
  int status = -1;      // the exit status; -1 when it did not exit
  std::string output;   // stdout and stderr
};

// `args` is appended to the program's path in a shell command line.
inline CliRun Tessera(const std::string& args) {
  const std::string cmd = std::string(TESSERA_CLI) + " " + args + " 2>&1";
  CliRun r;
  FILE* pipe = popen(cmd.c_str(), "r");
  if (pipe == nullptr) return r;
  char buf[4096];
  size_t n;
  while ((n = fread(buf, 1, sizeof(buf), pipe)) > 0) r.output.append(buf, n);
  const int raw = pclose(pipe);
  r.status = WIFEXITED(raw) ? WEXITSTATUS(raw) : -1;
  return r;
}

// The whole text of a file the command wrote ("" when there is none).
inline std::string ReadAll(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

}  // namespace tessera::testing
