#pragma once
// CSV exports of tester trials (e.g. Bose ElectroForce WinTest), read into a
// RawTrial in SI, and a deterministic writer.
//
// Reader format (a UTF-8 byte-order mark at the start is skipped):
//   - optionally, a tester's preamble: the first preamble_lines physical
//     lines, whatever they hold, returned as metadata lines (trimmed);
//   - optional comment lines starting with '#' before the header (synthetic
//     files carry '# synthetic: true' there); returned as metadata lines with
//     the '#' and one following space removed;
//   - a header row naming the columns (row 1), delimiter ',' by default (';'
//     and tab too); cells may be wrapped in double quotes, which may hold
//     the delimiter ("time, s"; "" inside is a literal quote), and are
//     trimmed of blanks; lines may end in LF, CRLF or (a file without any
//     LF) CR alone;
//   - numbers with the decimal point '.' by default, or a decimal comma
//     (decimal ',', with a delimiter other than ','), as European exports
//     write them;
//   - one row per sample (rows 2, 3, ...); blank lines and rows of empty
//     cells only (",,,") are skipped but still counted, so "row k" is the
//     k-th line from the header on;
//   - each quantity its own column (one column for two is an error);
//   - '#' lines after the header are errors (no silent data skipping).
// Columns are chosen by name with TrialColumns; other columns are ignored.
//
// Every problem throws TrialFileError, whose what() reads
//   "<file>: row <r> (line <l>), column '<name>': <problem>"
// with r 1-based counting the header as row 1 and l the physical line in the
// file: missing column, empty cell, non-numeric cell, NaN/inf, non-increasing
// time, a sampling gap (a time step > 1.5 x the median step), unknown unit.
#include <cstddef>
#include <istream>
#include <stdexcept>
#include <string>
#include <vector>

#include "io/trial_preprocessing.h"

namespace tessera {

class TrialFileError : public std::runtime_error {
 public:
  TrialFileError(std::string file, std::size_t row, std::size_t line, std::string column,
                 const std::string& problem);
  const std::string& file() const { return file_; }
  std::size_t row() const { return row_; }    // 1 = header; 0 = not tied to a row
  std::size_t line() const { return line_; }  // physical line, 1-based; 0 = unknown
  const std::string& column() const { return column_; }

 private:
  std::string file_;
  std::size_t row_;
  std::size_t line_;
  std::string column_;
};

// Which columns hold what, and in which units. Units (case-sensitive):
//   time:          "s" | "ms"
//   displacement:  "mm" | "m" | "um"
//   load:          "N" | "kN" | "lbf"      (1 lbf = 4.4482216152605 N)
//   command:       any of the displacement or load units, or "" (stored as is)
// The defaults describe the files WriteTrialCsv writes with default columns.
struct TrialColumns {
  std::string time = "time_s";
  std::string time_unit = "s";
  std::string displacement = "displacement_m";
  std::string displacement_unit = "m";
  std::string load = "load_N";
  std::string load_unit = "N";
  std::string command;  // empty: no command column
  std::string command_unit;
  char delimiter = ',';           // ',', ';' or '\t'
  char decimal = '.';             // '.' or ',' (then delimiter != ',')
  std::size_t preamble_lines = 0; // physical lines before the comments and header
};

struct TrialCsv {
  RawTrial trial;                           // SI
  std::vector<std::string> metadata_lines;  // comment lines before the header, '#' removed
  std::vector<std::string> header;          // column names as read
};

// Sampling gap threshold: a step more than this times the median step.
inline constexpr double kTrialCsvMaxStepOverMedian = 1.5;

// Reads `path`. Throws TrialFileError (also if the file cannot be opened or
// has no header or no data rows), std::invalid_argument for a delimiter or
// decimal mark outside those above or both ','.
TrialCsv ReadTrialCsv(const std::string& path, const TrialColumns& columns = {});

// Same, from a stream; `name` is used as the file in error messages.
TrialCsv ParseTrialCsv(std::istream& in, const std::string& name,
                       const TrialColumns& columns = {});

// SI value per unit for the given quantity ("time", "displacement", "load",
// "command"); throws std::invalid_argument for an unknown unit.
double TrialUnitToSi(const std::string& quantity, const std::string& unit);

// True for a load unit above ("N", "kN", "lbf"): a command column in one of
// these is a force set-point.
bool IsForceUnit(const std::string& unit);

// Writes trial to `path` atomically: everything goes to path + ".tmp", which
// is then renamed over `path` (so readers never see a half-written file).
// Layout: each comment line as "# <line>", then the header with the names in
// `columns`, then one row per sample with every value converted from SI to
// the column's unit and printed with "%.9g" (C locale), "\n" line ends; so the
// same input always gives byte-identical files. The command column is written
// iff trial.command is non-empty (named columns.command, or "command" if that
// is empty); columns' delimiter is used, its decimal mark and preamble are
// not (the writer always writes '.', no preamble). Throws
// std::invalid_argument for size mismatches, non-finite values, comment
// lines containing a newline, or unknown units, and
// std::runtime_error if the file cannot be written or renamed.
void WriteTrialCsv(const std::string& path, const RawTrial& trial,
                   const std::vector<std::string>& comment_lines = {},
                   const TrialColumns& columns = {});

}  // namespace tessera
