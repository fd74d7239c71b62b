// Tests for io/trial_csv.h: unit conversion, metadata, round trip,
// byte-identical rewrites, and each error's file/row/column.
#include "io/trial_csv.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <unistd.h>

#include "io/atomic_file.h"

namespace tessera {
namespace {

namespace fs = std::filesystem;

// %.9g keeps 9 significant digits: relative rounding <= 0.5e-8. Unit
// conversion adds ~1e-16. So a written-then-read value is within 5e-9
// relative; 1e-8 is the bound used.
constexpr double kNineDigitRelTol = 1e-8;

class TrialCsvFile : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("tessera_trial_csv_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  std::string Write(const std::string& name, const std::string& text) {
    const std::string path = (dir_ / name).string();
    std::ofstream(path, std::ios::binary) << text;
    return path;
  }

  static std::string Slurp(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    std::ostringstream ss;
    ss << in.rdbuf();
    return ss.str();
  }

  // Reads `text` and expects a TrialFileError naming file, row and column.
  void ExpectError(const std::string& text, std::size_t row, const std::string& column,
                   const std::string& problem_fragment, const TrialColumns& cols) {
    const std::string path = Write("bad.csv", text);
    try {
      ReadTrialCsv(path, cols);
      ADD_FAILURE() << "no error for:\n" << text;
    } catch (const TrialFileError& e) {
      const std::string what = e.what();
      EXPECT_NE(what.find(path), std::string::npos) << what;
      EXPECT_NE(what.find("row " + std::to_string(row)), std::string::npos) << what;
      EXPECT_NE(what.find("column '" + column + "'"), std::string::npos) << what;
      EXPECT_NE(what.find(problem_fragment), std::string::npos) << what;
      EXPECT_EQ(e.file(), path);
      EXPECT_EQ(e.row(), row);
      EXPECT_EQ(e.column(), column);
    }
  }

  // Tester-style columns: seconds, millimetres, newtons.
  static TrialColumns Elf() {
    TrialColumns c;
    c.time = "Time";
    c.time_unit = "s";
    c.displacement = "Disp";
    c.displacement_unit = "mm";
    c.load = "Load";
    c.load_unit = "N";
    return c;
  }

  fs::path dir_;
};

TEST_F(TrialCsvFile, ReadsTesterExportWithMetadataAndConvertsUnits) {
  const std::string path = Write("elf.csv",
                                 "# synthetic: true\n"
                                 "#seed: 7\n"
                                 "\"Time\",Disp,Load,Command\r\n"
                                 "0,0.5,10,1\r\n"
                                 "0.01,  0.75 ,+12.5,2\r\n"
                                 "\n"
                                 "0.02,1e0,-3,3\r\n");
  TrialColumns c = Elf();
  c.command = "Command";
  c.command_unit = "mm";
  const TrialCsv t = ReadTrialCsv(path, c);
  ASSERT_EQ(t.metadata_lines.size(), 2u);
  EXPECT_EQ(t.metadata_lines[0], "synthetic: true");
  EXPECT_EQ(t.metadata_lines[1], "seed: 7");
  ASSERT_EQ(t.header.size(), 4u);
  EXPECT_EQ(t.header[0], "Time");
  ASSERT_EQ(t.trial.time_s.size(), 3u);
  EXPECT_DOUBLE_EQ(t.trial.time_s[1], 0.01);
  EXPECT_DOUBLE_EQ(t.trial.displacement_m[1], 0.75e-3);  // 0.75 mm
  EXPECT_DOUBLE_EQ(t.trial.displacement_m[2], 1e-3);
  EXPECT_DOUBLE_EQ(t.trial.load_N[1], 12.5);
  EXPECT_DOUBLE_EQ(t.trial.load_N[2], -3.0);
  EXPECT_DOUBLE_EQ(t.trial.command[2], 3e-3);
}

// A European tester's export: a preamble of unmarked lines, ';' between
// cells and decimal commas; and a tab-separated one.
TEST_F(TrialCsvFile, ReadsAPreambleSemicolonsDecimalCommasAndTabs) {
  const std::string path = Write("eu.csv",
                                 "ElectroForce export\r\n"
                                 "Specimen; 11L; medial\r\n"
                                 "\r\n"
                                 "# synthetic: true\r\n"
                                 "Time;Disp;Load\r\n"
                                 "0;0,5;10\r\n"
                                 "0,01;  0,75 ;+12,5\r\n"
                                 "0,02;1e0;-3,25\r\n");
  TrialColumns c = Elf();
  c.delimiter = ';';
  c.decimal = ',';
  c.preamble_lines = 3;
  const TrialCsv t = ReadTrialCsv(path, c);
  // The preamble's lines as they are (trimmed), then the comment's.
  ASSERT_EQ(t.metadata_lines.size(), 4u);
  EXPECT_EQ(t.metadata_lines[0], "ElectroForce export");
  EXPECT_EQ(t.metadata_lines[1], "Specimen; 11L; medial");
  EXPECT_EQ(t.metadata_lines[2], "");
  EXPECT_EQ(t.metadata_lines[3], "synthetic: true");
  ASSERT_EQ(t.trial.time_s.size(), 3u);
  EXPECT_DOUBLE_EQ(t.trial.time_s[1], 0.01);
  EXPECT_DOUBLE_EQ(t.trial.displacement_m[1], 0.75e-3);
  EXPECT_DOUBLE_EQ(t.trial.displacement_m[2], 1e-3);
  EXPECT_DOUBLE_EQ(t.trial.load_N[1], 12.5);
  EXPECT_DOUBLE_EQ(t.trial.load_N[2], -3.25);
  // Rows still count from the header: the preamble does not shift them.
  c.preamble_lines = 1;
  ExpectError("ElectroForce export\nTime;Disp;Load\n0;1;2\n0,01;x;2\n", 3, "Disp", "non-numeric", c);

  TrialColumns tab = Elf();
  tab.delimiter = '\t';
  const TrialCsv u = ReadTrialCsv(Write("tab.csv", "Time\tDisp\tLoad\n0\t0.5\t10\n0.01\t0.75\t12.5\n"), tab);
  ASSERT_EQ(u.trial.load_N.size(), 2u);
  EXPECT_DOUBLE_EQ(u.trial.load_N[1], 12.5);

  // Decimal commas read with the point: the message says what to set.
  TrialColumns semi = Elf();
  semi.delimiter = ';';
  ExpectError("Time;Disp;Load\n0;1;2\n0.01;0,75;2\n", 3, "Disp", "(a decimal comma? set the data's format.decimal to ',')",
              semi);
  ExpectError("Time;Disp;Load\n0;1;2\n0.01;a,b;2\n", 3, "Disp", "non-numeric cell 'a,b'", semi);
  // A decimal comma needs another delimiter; marks other than these are refused.
  TrialColumns both = Elf();
  both.decimal = ',';
  EXPECT_THROW(ReadTrialCsv(path, both), std::invalid_argument);
  TrialColumns pipe = Elf();
  pipe.delimiter = '|';
  EXPECT_THROW(ReadTrialCsv(path, pipe), std::invalid_argument);
}

// Excel and other Windows tools start a UTF-8 file with a byte-order mark:
// it is not part of the first column's name.
TEST_F(TrialCsvFile, AByteOrderMarkIsNotPartOfTheHeader) {
  const TrialCsv t = ReadTrialCsv(Write("bom.csv", "\xEF\xBB\xBFTime,Disp,Load\n0,0.5,10\n0.01,0.75,12.5\n"), Elf());
  EXPECT_EQ(t.header[0], "Time");
  ASSERT_EQ(t.trial.load_N.size(), 2u);
  // Before a comment line, and before a preamble, too.
  TrialColumns c = Elf();
  c.preamble_lines = 1;
  const TrialCsv u =
      ReadTrialCsv(Write("bom2.csv", "\xEF\xBB\xBF" "Export\n# c\nTime,Disp,Load\n0,0.5,10\n0.01,0.75,12.5\n"), c);
  EXPECT_EQ(u.metadata_lines[0], "Export");
  EXPECT_EQ(u.metadata_lines[1], "c");
  // A first byte 0xEF that does not start a mark is read as it is.
  ExpectError("\xEFx,Disp,Load\n0,1,2\n", 1, "Time", "missing time column", Elf());
}

TEST_F(TrialCsvFile, OtherUnits) {
  // 250 ms = 0.25 s; 2000 um = 2 mm = 2e-3 m; 1.5 kN = 1500 N;
  // 1 lbf = 0.45359237 kg * 9.80665 m/s^2 = 4.4482216152605 N.
  const std::string path = Write("u.csv", "t,d,f\n0,2000,1.5\n250,0,1\n500,0,2\n");
  TrialColumns c;
  c.time = "t"; c.time_unit = "ms";
  c.displacement = "d"; c.displacement_unit = "um";
  c.load = "f"; c.load_unit = "kN";
  TrialCsv t = ReadTrialCsv(path, c);
  EXPECT_DOUBLE_EQ(t.trial.time_s[1], 0.25);
  EXPECT_DOUBLE_EQ(t.trial.displacement_m[0], 2e-3);
  EXPECT_DOUBLE_EQ(t.trial.load_N[0], 1500.0);
  c.load_unit = "lbf";
  t = ReadTrialCsv(path, c);
  EXPECT_DOUBLE_EQ(t.trial.load_N[1], 4.4482216152605);
}

TEST_F(TrialCsvFile, RoundTripAndByteIdenticalRewrite) {
  RawTrial r;
  for (int i = 0; i < 500; ++i) {
    const double t = 0.01 * i;
    r.time_s.push_back(t);
    r.displacement_m.push_back(1e-3 * std::sin(2.0 * t) + 1.2345678901e-4);
    r.load_N.push_back(100.0 * std::cos(3.0 * t) - 1.0 / 3.0);
    r.command.push_back(1e-3 * t);
  }
  const std::vector<std::string> meta = {"synthetic: true", "generator: trial_csv_test"};
  TrialColumns c = Elf();
  c.command = "Cmd";
  c.command_unit = "mm";
  const std::string path = (dir_ / "out.csv").string();
  WriteTrialCsv(path, r, meta, c);
  EXPECT_FALSE(fs::exists(AtomicTemporaryPath(path)));
  const TrialCsv back = ReadTrialCsv(path, c);
  EXPECT_EQ(back.metadata_lines, meta);
  ASSERT_EQ(back.trial.time_s.size(), r.time_s.size());
  ASSERT_EQ(back.trial.command.size(), r.command.size());
  auto near = [](double got, double want) {
    return std::abs(got - want) <= kNineDigitRelTol * std::abs(want) + 1e-300;
  };
  for (std::size_t i = 0; i < r.time_s.size(); ++i) {
    EXPECT_TRUE(near(back.trial.time_s[i], r.time_s[i])) << i;
    EXPECT_TRUE(near(back.trial.displacement_m[i], r.displacement_m[i])) << i;
    EXPECT_TRUE(near(back.trial.load_N[i], r.load_N[i])) << i;
    EXPECT_TRUE(near(back.trial.command[i], r.command[i])) << i;
  }
  // Rerun: same bytes. Writing what was read back also reproduces the file
  // (9-digit values re-print as themselves).
  const std::string first = Slurp(path);
  WriteTrialCsv(path, r, meta, c);
  EXPECT_EQ(Slurp(path), first);
  WriteTrialCsv(path, back.trial, back.metadata_lines, c);
  EXPECT_EQ(Slurp(path), first);
  EXPECT_EQ(first.substr(0, first.find('\n')), "# synthetic: true");
  EXPECT_NE(first.find("\nTime,Disp,Load,Cmd\n0,0.123456789,"), std::string::npos)
      << first.substr(0, 200);  // 1.2345678901e-4 m = 0.123456789 mm at 9 digits
}

TEST_F(TrialCsvFile, WriterRejectsBadInput) {
  RawTrial r;
  r.time_s = {0.0, 1.0};
  r.displacement_m = {0.0};
  r.load_N = {0.0, 0.0};
  const std::string path = (dir_ / "w.csv").string();
  EXPECT_THROW(WriteTrialCsv(path, r), std::invalid_argument);
  r.displacement_m = {0.0, NAN};
  EXPECT_THROW(WriteTrialCsv(path, r), std::invalid_argument);
  r.displacement_m = {0.0, 0.0};
  EXPECT_THROW(WriteTrialCsv(path, r, {"two\nlines"}), std::invalid_argument);
  TrialColumns c;
  c.load_unit = "kg";
  EXPECT_THROW(WriteTrialCsv(path, r, {}, c), std::invalid_argument);
  EXPECT_FALSE(fs::exists(path));
  EXPECT_THROW(WriteTrialCsv((dir_ / "no_such_dir" / "w.csv").string(), r), std::runtime_error);
}

// Each error: the message names the file, the 1-based row (header = row 1,
// comment lines before it not counted) and the column.
TEST_F(TrialCsvFile, MissingColumn) {
  ExpectError("# c\nTime,Disp\n0,1\n", 1, "Load", "missing load column", Elf());
}

TEST_F(TrialCsvFile, NonNumericCell) {
  ExpectError("# c\n# d\nTime,Disp,Load\n0,1,2\n0.01,abc,2\n", 3, "Disp", "non-numeric", Elf());
  ExpectError("Time,Disp,Load\n0,1,2\n0.01,1.5x,2\n", 3, "Disp", "non-numeric", Elf());
}

TEST_F(TrialCsvFile, EmptyCell) {
  ExpectError("Time,Disp,Load\n0,1,2\n0.01,1,\n", 3, "Load", "empty cell", Elf());
  ExpectError("Time,Disp,Load\n0,1,2\n0.01,1\n", 3, "Load", "empty cell", Elf());
  ExpectError("Time,Disp,Load\n0,1,2\n0.01,,3\n", 3, "Disp", "empty cell", Elf());
}

TEST_F(TrialCsvFile, NanAndInf) {
  ExpectError("Time,Disp,Load\n0,1,2\n0.01,1,2\n0.02,nan,2\n", 4, "Disp", "NaN or infinite",
              Elf());
  ExpectError("Time,Disp,Load\n0,1,inf\n", 2, "Load", "NaN or infinite", Elf());
  ExpectError("Time,Disp,Load\n0,1,-Infinity\n", 2, "Load", "NaN or infinite", Elf());
  // Finite but beyond any tester's range: its square overflowed the RMSE to inf.
  ExpectError("Time,Disp,Load\n0,1,2\n0.01,1e200,2\n", 3, "Disp", "beyond +-1e9", Elf());
  ExpectError("Time,Disp,Load\n0,1,-2e9\n", 2, "Load", "beyond +-1e9", Elf());
}

TEST_F(TrialCsvFile, NonIncreasingTime) {
  ExpectError("Time,Disp,Load\n0,1,2\n0.01,1,2\n0.01,1,2\n", 4, "Time", "not increasing", Elf());
  ExpectError("Time,Disp,Load\n0,1,2\n0.01,1,2\n0.005,1,2\n", 4, "Time", "not increasing",
              Elf());
}

TEST_F(TrialCsvFile, SamplingGap) {
  // Steps 0.01 s except one of 0.02 s (2x the 0.01 s median > 1.5x), which
  // ends at the row with t = 0.05: header row 1, t = 0 is row 2, ..., t = 0.03
  // row 5, t = 0.05 row 6.
  ExpectError("Time,Disp,Load\n0,0,0\n0.01,0,0\n0.02,0,0\n0.03,0,0\n0.05,0,0\n0.06,0,0\n", 6,
              "Time", "sampling gap", Elf());
  // 1.4x the median is accepted (jitter, not a gap).
  const std::string ok = Write("ok.csv", "Time,Disp,Load\n0,0,0\n0.01,0,0\n0.024,0,0\n0.034,0,0\n");
  EXPECT_NO_THROW(ReadTrialCsv(ok, Elf()));
}

TEST_F(TrialCsvFile, UnknownUnit) {
  TrialColumns c = Elf();
  c.displacement_unit = "inch";
  ExpectError("Time,Disp,Load\n0,1,2\n", 1, "Disp", "unknown displacement unit 'inch'", c);
  c = Elf();
  c.time_unit = "min";
  ExpectError("Time,Disp,Load\n0,1,2\n", 1, "Time", "unknown time unit", c);
  c = Elf();
  c.load_unit = "kgf";
  ExpectError("Time,Disp,Load\n0,1,2\n", 1, "Load", "unknown load unit", c);
}

TEST_F(TrialCsvFile, StructuralErrors) {
  ExpectError("# only comments\n", 1, "Time", "no header", Elf());
  ExpectError("Time,Disp,Load\n", 2, "Time", "no data rows", Elf());
  ExpectError("Time,Disp,Load\n0,1,2\n# late comment\n", 3, "Time", "comment line", Elf());
  ExpectError("Time,Disp,Load\n0,1,2,9\n", 2, "#4", "more cells", Elf());
  ExpectError("Time,Disp,Load,Disp\n0,1,2,3\n", 1, "Disp", "more than once", Elf());
  try {
    ReadTrialCsv((dir_ / "absent.csv").string(), Elf());
    ADD_FAILURE();
  } catch (const TrialFileError& e) {
    EXPECT_NE(std::string(e.what()).find("absent.csv"), std::string::npos);
  }
}

// Spreadsheet-style exports: a quoted cell holds the delimiter ("time, s"),
// "" is a literal quote, and a row of empty cells (",,,") is a blank line.
TEST_F(TrialCsvFile, QuotedCellsMayHoldTheDelimiterAndEmptyRowsAreBlank) {
  TrialColumns c = Elf();
  c.time = "time, s";
  c.displacement = "disp \"LVDT\", mm";
  c.load = "load, N";
  const std::string path = Write("quoted.csv",
                                 "\"time, s\" , \"disp \"\"LVDT\"\", mm\",\"load, N\"\n"
                                 "0,\"1.5\",2\n"
                                 "0.01, 1.25 ,\" 3 \"\n"
                                 ",,\n"
                                 " , ,\n");
  const TrialCsv t = ReadTrialCsv(path, c);
  ASSERT_EQ(t.header.size(), 3u);
  EXPECT_EQ(t.header[0], "time, s");
  EXPECT_EQ(t.header[1], "disp \"LVDT\", mm");
  ASSERT_EQ(t.trial.time_s.size(), 2u);
  EXPECT_DOUBLE_EQ(t.trial.displacement_m[0], 1.5e-3);
  EXPECT_DOUBLE_EQ(t.trial.displacement_m[1], 1.25e-3);
  EXPECT_DOUBLE_EQ(t.trial.load_N[1], 3.0);
  // A quote never closed on its line is text, read unquoted: a lone '"'
  // (a ditto mark) in a column not used does not matter; in one used it is
  // a non-numeric cell, and in a header the name it spoils is missing.
  const TrialCsv ditto = ReadTrialCsv(Write("ditto.csv", "Time,Disp,Load,Note\n0,1,2,x\n0.01,1,2,\"\n"), Elf());
  EXPECT_EQ(ditto.trial.time_s.size(), 2u);
  ExpectError("Time,Disp,Load\n0,1,2\n0.01,\"1,2\n", 3, "Disp", "non-numeric cell '\"1'", Elf());
  ExpectError("Time,\"Disp,Load\n0,1,2\n", 1, "Disp", "missing displacement column", Elf());
}

// Line ends: LF, CRLF and (classic Mac OS) CR alone read as the same rows,
// row numbers included.
TEST_F(TrialCsvFile, LineEndsInLfCrlfOrCrAloneReadTheSame) {
  const std::string lf = "# c\nTime,Disp,Load\n0,1,2\n0.01,1.5,3\n";
  std::string crlf, cr;
  for (char ch : lf) {
    crlf += ch == '\n' ? std::string("\r\n") : std::string(1, ch);
    cr += ch == '\n' ? '\r' : ch;
  }
  for (const std::string& text : {lf, crlf, cr}) {
    const TrialCsv t = ReadTrialCsv(Write("ends.csv", text), Elf());
    ASSERT_EQ(t.trial.time_s.size(), 2u);
    EXPECT_DOUBLE_EQ(t.trial.displacement_m[1], 1.5e-3);
    EXPECT_EQ(t.metadata_lines.size(), 1u);
  }
  ExpectError("Time,Disp,Load\r0,1,2\r0.01,x,3\r", 3, "Disp", "non-numeric", Elf());
}

// One CSV column mapped to two quantities is a mistake in the mapping, not
// data: the load would be the displacement.
TEST_F(TrialCsvFile, OneColumnForTwoQuantitiesIsAnError) {
  TrialColumns c = Elf();
  c.load = "Disp";
  ExpectError("Time,Disp,Load\n0,1,2\n", 1, "Disp", "selected for both displacement and load", c);
  c = Elf();
  c.command = "Load";
  c.command_unit = "N";
  ExpectError("Time,Disp,Load\n0,1,2\n", 1, "Load", "selected for both load and command", c);
}

// A leading '+' is allowed, a second sign after it is not ("+-0.01" is no
// number, not -0.01).
TEST_F(TrialCsvFile, ASignAfterAPlusIsNonNumeric) {
  ExpectError("Time,Disp,Load\n0,1,2\n+-0.01,1,2\n", 3, "Time", "non-numeric cell '+-0.01'", Elf());
  ExpectError("Time,Disp,Load\n0,++1,2\n", 2, "Disp", "non-numeric", Elf());
  const std::string ok = Write("plus.csv", "Time,Disp,Load\n+0,+1,-2\n");
  const TrialCsv t = ReadTrialCsv(ok, Elf());
  EXPECT_DOUBLE_EQ(t.trial.displacement_m[0], 1e-3);
  EXPECT_DOUBLE_EQ(t.trial.load_N[0], -2.0);
}

TEST(TrialCsvUnits, Factors) {
  EXPECT_DOUBLE_EQ(TrialUnitToSi("time", "ms"), 1e-3);
  EXPECT_DOUBLE_EQ(TrialUnitToSi("displacement", "mm"), 1e-3);
  EXPECT_DOUBLE_EQ(TrialUnitToSi("displacement", "um"), 1e-6);
  EXPECT_DOUBLE_EQ(TrialUnitToSi("load", "kN"), 1e3);
  EXPECT_DOUBLE_EQ(TrialUnitToSi("command", ""), 1.0);
  EXPECT_DOUBLE_EQ(TrialUnitToSi("command", "lbf"), 4.4482216152605);
  EXPECT_THROW(TrialUnitToSi("load", "g"), std::invalid_argument);
}

}  // namespace
}  // namespace tessera
