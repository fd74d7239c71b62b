// Atomic output and the whole-file reader (io/atomic_file.h).
#include "io/atomic_file.h"

#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

namespace tessera {
namespace fs = std::filesystem;
namespace {

class AtomicFileTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("tessera_atomic_file_test." + std::to_string(::getpid()));
    fs::remove_all(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_;
};

TEST_F(AtomicFileTest, WrittenBytesReadBackWholeAndNoTemporaryIsLeft) {
  MakeDirectories((dir_ / "a" / "b").string());
  const std::string path = (dir_ / "a" / "b" / "f.tsv").string();
  // Binary content, an embedded NUL and no final newline survive the trip.
  const std::string text = std::string("x\t1\r\ny\0z", 8);
  WriteFileAtomically(path, text);
  EXPECT_EQ(ReadFileText(path), text);
  WriteFileAtomically(path, "second");
  EXPECT_EQ(ReadFileText(path), "second");
  int entries = 0;
  for (const auto& e : fs::directory_iterator(dir_ / "a" / "b")) {
    (void)e;
    ++entries;
  }
  EXPECT_EQ(entries, 1);  // the temporary was renamed into place
}

TEST_F(AtomicFileTest, MissingFileReadsEmptyAndUnwritablePathThrows) {
  EXPECT_EQ(ReadFileText((dir_ / "none.txt").string()), "");
  EXPECT_THROW(WriteFileAtomically((dir_ / "no-such-dir" / "f.txt").string(), "x"), std::runtime_error);
}

// A process id that no longer exists: a child that has exited and been reaped.
pid_t DeadPid() {
  const pid_t pid = ::fork();
  if (pid == 0) ::_exit(0);
  int status = 0;
  ::waitpid(pid, &status, 0);
  return pid;
}

TEST_F(AtomicFileTest, OrphanedTemporariesOfDeadWritersAreRemovedOthersKept) {
  MakeDirectories((dir_ / "sub").string());
  const std::string own = AtomicTemporaryPath((dir_ / "fit.json").string());
  // The temporary's name: "<path>.tmp.<host>.<pid>", this process's pid last.
  const std::string pid = std::to_string(::getpid());
  ASSERT_EQ(own.substr(own.size() - pid.size()), pid);
  const std::string prefix = own.substr(0, own.size() - pid.size());  // ".../fit.json.tmp.<host>."
  auto touch = [](const std::string& p) { std::ofstream(p) << "partial"; };
  const std::string dead = prefix + std::to_string(DeadPid());
  const std::string dead_table = (dir_ / "summary.md").string() +
                                 prefix.substr(prefix.rfind(".tmp.")) + std::to_string(DeadPid());
  const std::string live = own;                                         // this process: alive
  const std::string other_host = (dir_ / "fit.json.tmp.node-b.1").string();  // another host's
  const std::string not_ours = (dir_ / "notes.tmp.txt").string();           // no pid suffix
  const std::string nested = (dir_ / "sub").string() + "/x" + prefix.substr(prefix.rfind(".tmp.")) +
                             std::to_string(DeadPid());                     // a subfolder
  for (const std::string& p : {dead, dead_table, live, other_host, not_ours, nested}) touch(p);
  EXPECT_EQ(RemoveOrphanedTemporaries(dir_.string()), 2);
  EXPECT_FALSE(fs::exists(dead));
  EXPECT_FALSE(fs::exists(dead_table));
  for (const std::string& p : {live, other_host, not_ours, nested}) EXPECT_TRUE(fs::exists(p)) << p;
  EXPECT_EQ(RemoveOrphanedTemporaries((dir_ / "no-such-dir").string()), 0);
}

}  // namespace
}  // namespace tessera
