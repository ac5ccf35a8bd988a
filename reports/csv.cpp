#include "reports/csv.h"

#include <algorithm>
#include <charconv>
#include <limits>
#include <cmath>
#include <stdexcept>

namespace skillspace::reports {

std::string formatNumber(double x) {
  if (std::isnan(x)) return "nan";
  if (std::isinf(x)) return x > 0 ? "inf" : "-inf";
  char buf[64];
  auto res = std::to_chars(buf, buf + sizeof buf, x);
  return std::string(buf, res.ptr);
}

std::string quoteCsvField(std::string_view s) {
  if (s.find_first_of(",\"\n\r") == std::string_view::npos) return std::string(s);
  std::string q = "\"";
  for (char c : s) {
    if (c == '"') q += '"';
    q += c;
  }
  return q + "\"";
}

CsvWriter::CsvWriter(const std::filesystem::path& path, std::vector<std::string> header)
    : out_(path), header_(std::move(header)) {
  for (std::size_t i = 0; i < header_.size(); ++i) out_.stream() << (i ? "," : "") << quoteCsvField(header_[i]);
  out_.stream() << '\n';
}

std::string csvLine(const std::vector<CsvValue>& values) {
  std::string line;
  for (std::size_t i = 0; i < values.size(); ++i) {
    if (i) line += ',';
    const CsvValue& v = values[i];
    if (auto* s = std::get_if<std::string>(&v)) line += quoteCsvField(*s);
    else if (auto* n = std::get_if<long long>(&v)) line += std::to_string(*n);
    else line += formatNumber(std::get<double>(v));
  }
  return line + '\n';
}

void CsvWriter::row(const std::vector<CsvValue>& values) {
  if (values.size() != header_.size())
    throw std::logic_error("CsvWriter: row of " + std::to_string(values.size()) + " values for " +
                           std::to_string(header_.size()) + " columns in " + out_.path().string());
  out_.stream() << csvLine(values);
  ++rows_;
}

void CsvWriter::close() { out_.commit(); }

std::size_t CsvTable::column(const std::string& name) const {
  for (std::size_t i = 0; i < header.size(); ++i)
    if (header[i] == name) return i;
  throw CsvError(source + ": no column \"" + name + "\"");
}

bool parseCsvNumber(const std::string& field, double& value) {
  if (field == "nan") return value = std::numeric_limits<double>::quiet_NaN(), true;
  if (field == "inf") return value = std::numeric_limits<double>::infinity(), true;
  if (field == "-inf") return value = -std::numeric_limits<double>::infinity(), true;
  if (field.empty()) return false;
  const char* first = field.data();
  const char* last = first + field.size();
  const auto res = std::from_chars(first, last, value);
  return res.ec == std::errc() && res.ptr == last;
}

double CsvTable::number(std::size_t row, std::size_t column) const {
  double v = 0;
  const std::string& f = rows.at(row).at(column);
  if (!parseCsvNumber(f, v)) {
    std::string shown = f.size() > 40 ? f.substr(0, 37) + "..." : f;
    throw CsvError(source + ":" + std::to_string(row < lines.size() ? lines[row] : row + 2) + ": column " +
                   std::to_string(column + 1) + " (\"" + (column < header.size() ? header[column] : "") + "\"): \"" +
                   shown + "\" is not a number (a garbled file: regenerate it by rerunning the study)");
  }
  return v;
}

void CsvTable::requireNumbers(const std::vector<std::string>& columns) const {
  for (const auto& name : columns) {
    const std::size_t c = column(name);
    for (std::size_t r = 0; r < rows.size(); ++r) number(r, c);
  }
}

CsvTable readCsvChecked(const std::filesystem::path& path, const std::vector<std::string>& header,
                        const std::vector<std::string>& text_columns) {
  CsvTable t = readCsv(path);
  if (t.header != header) {
    std::string want, got;
    for (const auto& h : header) want += (want.empty() ? "" : ",") + h;
    for (const auto& h : t.header) got += (got.empty() ? "" : ",") + h;
    if (got.size() > 200) got = got.substr(0, 197) + "...";
    throw CsvError(path.string() + ":1: the header is \"" + got + "\", expected \"" + want +
                   "\" (a garbled file, or one of another study: regenerate it by rerunning the study)");
  }
  std::vector<std::string> numeric;
  for (const auto& h : header)
    if (std::find(text_columns.begin(), text_columns.end(), h) == text_columns.end()) numeric.push_back(h);
  t.requireNumbers(numeric);
  return t;
}

CsvTable readCsv(const std::filesystem::path& path) {
  const std::string text = readFile(path);
  CsvTable table;
  table.source = path.string();
  std::vector<std::string> fields;
  std::string field;
  bool quoted = false, any = false;
  std::size_t line = 1, row_line = 1;
  auto endRow = [&] {
    fields.push_back(field);
    field.clear();
    if (table.header.empty()) {
      table.header = std::move(fields);
    } else if (fields.size() != table.header.size()) {
      throw CsvError(path.string() + ":" + std::to_string(row_line) + ": " + std::to_string(fields.size()) +
                     " fields, but the header has " + std::to_string(table.header.size()) +
                     " (a garbled or truncated file: regenerate it by rerunning the study)");
    } else {
      table.rows.push_back(std::move(fields));
      table.lines.push_back(row_line);
    }
    fields.clear();
    any = false;
    row_line = line + 1;
  };
  for (std::size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (quoted) {
      if (c == '"' && i + 1 < text.size() && text[i + 1] == '"') field += '"', ++i;
      else if (c == '"') quoted = false;
      else field += c;
      if (c == '\n') ++line;
    } else if (c == '"') {
      quoted = true;
      any = true;
    } else if (c == ',') {
      fields.push_back(field);
      field.clear();
      any = true;
    } else if (c == '\n') {
      endRow();
      ++line;
    } else if (c != '\r') {
      field += c;
      any = true;
    }
  }
  if (quoted) throw CsvError(path.string() + ":" + std::to_string(row_line) + ": unterminated quoted field");
  if (any || !field.empty()) endRow();
  if (table.header.empty()) throw CsvError(path.string() + ": empty file, expected a header row");
  return table;
}

}  // namespace skillspace::reports
