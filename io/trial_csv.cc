#include "io/trial_csv.h"

#include <iterator>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <system_error>

#include "engine/units.h"
#include "io/atomic_file.h"

namespace tessera {
namespace {

// Conversion factors to SI. engine/units.h holds mm -> m; the others are
// local to the CSV loader (the only place that sees these units).
constexpr double kSecondPerMillisecond = 1e-3;
constexpr double kMetrePerMicrometre = 1e-6;
constexpr double kNewtonPerKilonewton = 1e3;
constexpr double kNewtonPerPoundForce = 4.4482216152605;  // exact by definition of lbf

bool DisplacementFactor(const std::string& unit, double* f) {
  if (unit == "m") *f = 1.0;
  else if (unit == "mm") *f = units::kMetrePerMillimetre;
  else if (unit == "um") *f = kMetrePerMicrometre;
  else return false;
  return true;
}

bool LoadFactor(const std::string& unit, double* f) {
  if (unit == "N") *f = 1.0;
  else if (unit == "kN") *f = kNewtonPerKilonewton;
  else if (unit == "lbf") *f = kNewtonPerPoundForce;
  else return false;
  return true;
}

bool UnitFactor(const std::string& quantity, const std::string& unit, double* f) {
  if (quantity == "time") {
    if (unit == "s") *f = 1.0;
    else if (unit == "ms") *f = kSecondPerMillisecond;
    else return false;
    return true;
  }
  if (quantity == "displacement") return DisplacementFactor(unit, f);
  if (quantity == "load") return LoadFactor(unit, f);
  if (quantity == "command") {
    if (unit.empty()) {
      *f = 1.0;
      return true;
    }
    return DisplacementFactor(unit, f) || LoadFactor(unit, f);
  }
  return false;
}

const char* AllowedUnits(const std::string& quantity) {
  if (quantity == "time") return "s, ms";
  if (quantity == "displacement") return "mm, m, um";
  if (quantity == "load") return "N, kN, lbf";
  return "mm, m, um, N, kN, lbf or empty";
}

std::string Trim(const std::string& s) {
  const char* ws = " \t\r\n";
  const auto b = s.find_first_not_of(ws);
  if (b == std::string::npos) return "";
  const auto e = s.find_last_not_of(ws);
  return s.substr(b, e - b + 1);
}

// A row's cells: split at the delimiters outside double quotes; a cell
// that starts with a quote (after blanks) runs to its closing quote, with ""
// inside for a literal quote, so "time, s" or "0,5" is one cell. Cells are
// trimmed of blanks, inside their quotes too. A quote never closed on its
// line is text (a lone '"' as a ditto mark): that cell is read as unquoted.
// (A quoted cell spanning lines is not read: rows are lines.)
void SplitCells(const std::string& line, char delim, std::vector<std::string>* cells) {
  cells->clear();
  std::size_t i = 0;
  const std::size_t n = line.size();
  auto is_blank = [](char ch) { return ch == ' ' || ch == '\t' || ch == '\r' || ch == '\n'; };
  while (true) {
    std::size_t j = i;
    while (j < n && line[j] != delim && is_blank(line[j])) ++j;
    std::string cell;
    bool quoted = false;
    if (j < n && line[j] == '"') {
      // Quoted: up to the closing quote, then blanks up to the delimiter.
      bool closed = false;
      const std::size_t open = j;
      for (++j; j < n; ++j) {
        if (line[j] != '"') {
          cell += line[j];
        } else if (j + 1 < n && line[j + 1] == '"') {
          cell += '"';
          ++j;
        } else {
          closed = true;
          ++j;
          break;
        }
      }
      quoted = closed;
      if (!closed) j = open;  // text, not a quote: read unquoted below
    }
    if (quoted) {
      std::string rest;
      while (j < n && line[j] != delim) rest += line[j++];
      cell = Trim(cell);
      // Text after the closing quote belongs to the cell (as before quotes
      // were split on): "a"b reads as the cell 'a"b' would, kept visible.
      if (!Trim(rest).empty()) cell = Trim(line.substr(i, j - i));
    } else {
      while (j < n && line[j] != delim) ++j;
      cell = Trim(line.substr(i, j - i));
    }
    cells->push_back(cell);
    if (j >= n) break;
    i = j + 1;  // past the delimiter
  }
}

std::string Message(const std::string& file, std::size_t row, std::size_t line,
                    const std::string& column, const std::string& problem) {
  std::ostringstream m;
  m << file << ": row " << row;
  if (line != 0) m << " (line " << line << ")";
  m << ", column '" << column << "': " << problem;
  return m.str();
}

// Reads a whole cell as a number (a leading '+' allowed), its decimal mark
// `decimal` ('.' or ','): std::errc() on success, from_chars's error, or
// invalid_argument when characters are left over.
std::errc ParseCell(const std::string& cell, char decimal, double* v) {
  std::string dotted;  // the cell with its decimal comma as a point
  if (decimal == ',') {
    dotted = cell;
    std::replace(dotted.begin(), dotted.end(), ',', '.');
  }
  const std::string& number = decimal == ',' ? dotted : cell;
  const char* first = number.data();
  const char* last = number.data() + number.size();
  if (first != last && *first == '+') {
    ++first;
    if (first != last && (*first == '+' || *first == '-')) return std::errc::invalid_argument;  // "+-1"
  }
  const auto res = std::from_chars(first, last, *v);
  if (res.ec != std::errc()) return res.ec;
  return res.ptr == last ? std::errc() : std::errc::invalid_argument;
}

struct Selected {
  std::string quantity;  // "time", ...
  std::string name;
  double factor = 1.0;
  std::size_t index = 0;
  std::vector<double>* target = nullptr;
};

}  // namespace

bool IsForceUnit(const std::string& unit) {
  double f = 0.0;
  return LoadFactor(unit, &f);
}

TrialFileError::TrialFileError(std::string file, std::size_t row, std::size_t line,
                               std::string column, const std::string& problem)
    : std::runtime_error(Message(file, row, line, column, problem)),
      file_(std::move(file)),
      row_(row),
      line_(line),
      column_(std::move(column)) {}

double TrialUnitToSi(const std::string& quantity, const std::string& unit) {
  double f = 0.0;
  if (!UnitFactor(quantity, unit, &f)) {
    throw std::invalid_argument("unknown " + quantity + " unit '" + unit + "' (allowed: " +
                                AllowedUnits(quantity) + ")");
  }
  return f;
}

TrialCsv ParseTrialCsv(std::istream& raw, const std::string& name, const TrialColumns& columns) {
  // Lines end in LF or CRLF (the CR is trimmed with the cell), or in CR
  // alone (classic Mac OS exports): a text without any LF has its CRs read
  // as line ends.
  std::string text((std::istreambuf_iterator<char>(raw)), std::istreambuf_iterator<char>());
  if (text.find('\n') == std::string::npos) std::replace(text.begin(), text.end(), '\r', '\n');
  std::istringstream in(text);
  if (columns.delimiter != ',' && columns.delimiter != ';' && columns.delimiter != '\t')
    throw std::invalid_argument("ParseTrialCsv: the delimiter must be ',', ';' or tab");
  if (columns.decimal != '.' && columns.decimal != ',')
    throw std::invalid_argument("ParseTrialCsv: the decimal mark must be '.' or ','");
  if (columns.decimal == columns.delimiter)
    throw std::invalid_argument("ParseTrialCsv: a decimal comma needs a delimiter other than ','");
  TrialCsv result;
  std::string line;
  std::size_t line_no = 0;
  std::size_t header_line = 0;

  // The next physical line; a UTF-8 byte-order mark (Windows tools write
  // one) is not part of the first line's text.
  auto next_line = [&]() {
    if (!std::getline(in, line)) return false;
    if (++line_no == 1 && line.compare(0, 3, "\xEF\xBB\xBF") == 0) line.erase(0, 3);
    return true;
  };
  // The tester's preamble, kept as it is.
  while (line_no < columns.preamble_lines && next_line()) result.metadata_lines.push_back(Trim(line));
  // Comment lines and the header.
  while (next_line()) {
    const std::string t = Trim(line);
    if (t.empty()) continue;
    if (t[0] == '#') {
      std::string meta = t.substr(1);
      if (!meta.empty() && meta[0] == ' ') meta.erase(0, 1);
      result.metadata_lines.push_back(meta);
      continue;
    }
    header_line = line_no;
    SplitCells(line, columns.delimiter, &result.header);
    break;
  }
  if (header_line == 0) {
    throw TrialFileError(name, 1, 0, columns.time, "no header row (file is empty or only comments)");
  }
  auto row_of = [&](std::size_t l) { return l - header_line + 1; };

  std::vector<Selected> sel;
  sel.push_back({"time", columns.time, 1.0, 0, &result.trial.time_s});
  sel.push_back({"displacement", columns.displacement, 1.0, 0, &result.trial.displacement_m});
  sel.push_back({"load", columns.load, 1.0, 0, &result.trial.load_N});
  if (!columns.command.empty()) {
    sel.push_back({"command", columns.command, 1.0, 0, &result.trial.command});
  }
  const std::string units_of[] = {columns.time_unit, columns.displacement_unit, columns.load_unit,
                                  columns.command_unit};
  for (std::size_t k = 0; k < sel.size(); ++k) {
    Selected& s = sel[k];
    if (!UnitFactor(s.quantity, units_of[k], &s.factor)) {
      throw TrialFileError(name, 1, header_line, s.name,
                           "unknown " + s.quantity + " unit '" + units_of[k] +
                               "' (allowed: " + AllowedUnits(s.quantity) + ")");
    }
    const auto it = std::find(result.header.begin(), result.header.end(), s.name);
    if (it == result.header.end()) {
      std::string have;
      for (const auto& h : result.header) have += (have.empty() ? "'" : ", '") + h + "'";
      throw TrialFileError(name, 1, header_line, s.name,
                           "missing " + s.quantity + " column (header has " + have + ")");
    }
    if (std::find(it + 1, result.header.end(), s.name) != result.header.end()) {
      throw TrialFileError(name, 1, header_line, s.name, "column name appears more than once");
    }
    s.index = static_cast<std::size_t>(it - result.header.begin());
    // One column for two quantities (e.g. load and displacement both
    // 'displacement_mm') is a mistake in the column mapping.
    for (std::size_t q = 0; q < k; ++q)
      if (sel[q].index == s.index)
        throw TrialFileError(name, 1, header_line, s.name,
                             "column selected for both " + sel[q].quantity + " and " + s.quantity);
  }

  // Data rows.
  std::vector<std::size_t> sample_lines;
  while (std::getline(in, line)) {
    ++line_no;
    const std::string t = Trim(line);
    if (t.empty()) continue;
    const std::size_t row = row_of(line_no);
    if (t[0] == '#') {
      throw TrialFileError(name, row, line_no, sel[0].name,
                           "comment line after the header (comments must precede it)");
    }
    std::vector<std::string> cells;
    SplitCells(line, columns.delimiter, &cells);
    // A row of empty cells only (",,,": spreadsheets end exports so) is a
    // blank line.
    if (std::all_of(cells.begin(), cells.end(), [](const std::string& c) { return c.empty(); })) continue;
    for (std::size_t c = result.header.size(); c < cells.size(); ++c) {
      if (!cells[c].empty()) {
        throw TrialFileError(name, row, line_no, "#" + std::to_string(c + 1),
                             "row has more cells (" + std::to_string(cells.size()) +
                                 ") than the header (" + std::to_string(result.header.size()) +
                                 ")");
      }
    }
    for (const Selected& s : sel) {
      if (s.index >= cells.size() || cells[s.index].empty()) {
        throw TrialFileError(name, row, line_no, s.name, "empty cell");
      }
      const std::string& cell = cells[s.index];
      double v = 0.0;
      const std::errc ec = ParseCell(cell, columns.decimal, &v);
      if (ec == std::errc::result_out_of_range) {
        throw TrialFileError(name, row, line_no, s.name, "value '" + cell + "' out of range");
      }
      if (ec != std::errc()) {
        // A number written with a decimal comma, read with the point.
        double x = 0.0;
        const bool comma = columns.decimal == '.' && cell.find(',') != std::string::npos &&
                           ParseCell(cell, ',', &x) == std::errc();
        const std::string hint = comma ? " (a decimal comma? set the data's format.decimal to ',')" : "";
        throw TrialFileError(name, row, line_no, s.name, "non-numeric cell '" + cell + "'" + hint);
      }
      if (!std::isfinite(v)) {
        throw TrialFileError(name, row, line_no, s.name, "NaN or infinite value '" + cell + "'");
      }
      // A displacement, load or command beyond any tester's range in any of
      // the file's units (mm, N, ...): a corrupt cell, whose square would
      // overflow the error measures. (Times are re-zeroed at the trigger, so
      // an export's absolute clock, e.g. Unix seconds, is fine.)
      if (s.target != &result.trial.time_s && !(std::abs(v) <= 1e9)) {
        throw TrialFileError(name, row, line_no, s.name, "value '" + cell + "' beyond +-1e9 (a corrupt cell?)");
      }
      const double si = v * s.factor;
      if (!std::isfinite(si)) {
        throw TrialFileError(name, row, line_no, s.name,
                             "value '" + cell + "' overflows after conversion to SI");
      }
      s.target->push_back(si);
    }
    const std::vector<double>& time = result.trial.time_s;
    const std::size_t k = time.size() - 1;
    if (k > 0 && !(time[k] > time[k - 1])) {
      std::ostringstream p;
      p.precision(9);
      p << "time not increasing (" << time[k] << " s after " << time[k - 1] << " s)";
      throw TrialFileError(name, row, line_no, sel[0].name, p.str());
    }
    sample_lines.push_back(line_no);
  }
  const std::vector<double>& time = result.trial.time_s;
  if (time.empty()) {
    throw TrialFileError(name, 2, header_line + 1, sel[0].name, "no data rows");
  }

  // Sampling gaps.
  if (time.size() >= 3) {
    std::vector<double> steps(time.size() - 1);
    for (std::size_t i = 0; i + 1 < time.size(); ++i) steps[i] = time[i + 1] - time[i];
    std::vector<double> sorted = steps;
    const std::size_t mid = sorted.size() / 2;
    std::nth_element(sorted.begin(), sorted.begin() + static_cast<std::ptrdiff_t>(mid),
                     sorted.end());
    double median = sorted[mid];
    if (sorted.size() % 2 == 0) {
      median = 0.5 * (median + *std::max_element(sorted.begin(),
                                                 sorted.begin() + static_cast<std::ptrdiff_t>(mid)));
    }
    for (std::size_t i = 0; i < steps.size(); ++i) {
      if (steps[i] > kTrialCsvMaxStepOverMedian * median) {
        std::ostringstream p;
        p.precision(9);
        p << "sampling gap: time step " << steps[i] << " s before this row exceeds "
          << kTrialCsvMaxStepOverMedian << " x the median step " << median << " s";
        const std::size_t l = sample_lines[i + 1];
        throw TrialFileError(name, row_of(l), l, sel[0].name, p.str());
      }
    }
  }
  return result;
}

TrialCsv ReadTrialCsv(const std::string& path, const TrialColumns& columns) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw TrialFileError(path, 0, 0, "", "cannot open file");
  return ParseTrialCsv(in, path, columns);
}

void WriteTrialCsv(const std::string& path, const RawTrial& trial,
                   const std::vector<std::string>& comment_lines, const TrialColumns& columns) {
  const std::size_t n = trial.time_s.size();
  if (trial.displacement_m.size() != n || trial.load_N.size() != n ||
      (!trial.command.empty() && trial.command.size() != n)) {
    throw std::invalid_argument("WriteTrialCsv: column sizes differ");
  }
  for (const std::string& c : comment_lines) {
    if (c.find_first_of("\r\n") != std::string::npos) {
      throw std::invalid_argument("WriteTrialCsv: comment line contains a newline");
    }
  }
  struct Out {
    std::string name;
    const std::vector<double>* values;
    double factor;
  };
  std::vector<Out> outs = {
      {columns.time, &trial.time_s, TrialUnitToSi("time", columns.time_unit)},
      {columns.displacement, &trial.displacement_m,
       TrialUnitToSi("displacement", columns.displacement_unit)},
      {columns.load, &trial.load_N, TrialUnitToSi("load", columns.load_unit)}};
  if (!trial.command.empty()) {
    outs.push_back({columns.command.empty() ? std::string("command") : columns.command,
                    &trial.command, TrialUnitToSi("command", columns.command_unit)});
  }

  std::string text;
  text.reserve(64 + n * 16 * outs.size());
  for (const std::string& c : comment_lines) text += "# " + c + "\n";
  for (std::size_t k = 0; k < outs.size(); ++k) {
    if (k) text += columns.delimiter;
    text += outs[k].name;
  }
  text += "\n";
  char buf[64];
  for (std::size_t i = 0; i < n; ++i) {
    for (std::size_t k = 0; k < outs.size(); ++k) {
      const double si = (*outs[k].values)[i];
      if (!std::isfinite(si)) {
        throw std::invalid_argument("WriteTrialCsv: non-finite " + outs[k].name + " at sample " +
                                    std::to_string(i));
      }
      // to_chars(general, 9) is "%.9g" without the locale dependence.
      const auto res =
          std::to_chars(buf, buf + sizeof(buf), si / outs[k].factor, std::chars_format::general, 9);
      if (k) text += columns.delimiter;
      text.append(buf, res.ptr);
    }
    text += "\n";
  }

  // The same atomic write as every other output (a temporary renamed into
  // place), so a killed writer leaves no partial CSV under its final name.
  WriteFileAtomically(path, text);
}

}  // namespace tessera
