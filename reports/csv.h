// The one CSV writer (and reader) of every run output: a header row, then one observation per row.
// Numbers are written in the shortest form that reads back to the same double. Files are written
// atomically (see atomic_file.h): a run that stops early leaves no half-written CSV.
#pragma once

#include <filesystem>
#include <stdexcept>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

#include "reports/atomic_file.h"

namespace skillspace::reports {

using CsvValue = std::variant<std::string, long long, double>;

class CsvWriter {
 public:
  CsvWriter(const std::filesystem::path& path, std::vector<std::string> header);
  // Appends one row; its size must equal the header's (throws std::logic_error otherwise).
  void row(const std::vector<CsvValue>& values);
  // Renames the file into place. Without close(), the destructor discards the rows.
  void close();
  std::size_t rowCount() const { return rows_; }
  const std::vector<std::string>& header() const { return header_; }

 private:
  AtomicOfstream out_;
  std::vector<std::string> header_;
  std::size_t rows_ = 0;
};

// Formats a double in the shortest round-trip form ("nan", "inf", "-inf" for non-finite values).
std::string formatNumber(double x);
// Quotes a field when it holds a comma, quote or newline (RFC 4180).
std::string quoteCsvField(std::string_view s);
// One CSV line as CsvWriter writes it: fields quoted, numbers in shortest round-trip form, '\n' at the end.
std::string csvLine(const std::vector<CsvValue>& values);

struct CsvTable {
  std::vector<std::string> header;
  std::vector<std::vector<std::string>> rows;
  // The index of a column; throws std::runtime_error naming the file and the column when absent.
  std::size_t column(const std::string& name) const;
  std::string source;  // the file it came from, for messages
  std::vector<std::size_t> lines;  // lines[i]: the 1-based line of the file where rows[i] starts
  // The number in row `row`, column `column` (a decimal or "nan", "inf", "-inf", as formatNumber writes);
  // throws CsvError naming the file, line and column for anything else.
  double number(std::size_t row, std::size_t column) const;
  // Checks that every cell of the named columns is a number (number()); throws CsvError at the first that is not.
  void requireNumbers(const std::vector<std::string>& columns) const;
};

// A malformed or garbled CSV file (bad user input at the CLI: exit 2); the message names the file, line and
// column.
struct CsvError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// Parses a whole field as a number as formatNumber writes it (and integers); false for anything else.
bool parseCsvNumber(const std::string& field, double& value);

// Reads `path` and checks it is a file of the study's schema: the header equals `header`, and every cell
// of a column not in `text_columns` is a number. Throws CsvError naming the file, line and column.
CsvTable readCsvChecked(const std::filesystem::path& path, const std::vector<std::string>& header,
                        const std::vector<std::string>& text_columns);

// Reads a CSV written by CsvWriter (RFC 4180 quoting). Throws CsvError naming the file and line on a
// malformed file (a row whose field count differs from the header's); readFile's errors for a file that is
// missing, not regular or too large.
CsvTable readCsv(const std::filesystem::path& path);

}  // namespace skillspace::reports
