// Atomic output and the whole-file reader (io/atomic_file.h).
#include "io/atomic_file.h"

#include <filesystem>
#include <string>

#include <gtest/gtest.h>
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

}  // namespace
}  // namespace tessera
