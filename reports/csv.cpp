#include "reports/csv.h"

#include <charconv>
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
  throw std::runtime_error(source + ": no column \"" + name + "\"");
}

CsvTable readCsv(const std::filesystem::path& path) {
  const std::string text = readFile(path);
  CsvTable table;
  table.source = path.string();
  std::vector<std::string> fields;
  std::string field;
  bool quoted = false, any = false;
  std::size_t line = 1;
  auto endRow = [&] {
    fields.push_back(field);
    field.clear();
    if (table.header.empty()) {
      table.header = std::move(fields);
    } else if (fields.size() != table.header.size()) {
      throw std::runtime_error(path.string() + ":" + std::to_string(line) + ": " + std::to_string(fields.size()) +
                               " fields, but the header has " + std::to_string(table.header.size()));
    } else {
      table.rows.push_back(std::move(fields));
    }
    fields.clear();
    any = false;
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
  if (quoted) throw std::runtime_error(path.string() + ": unterminated quoted field");
  if (any || !field.empty()) endRow();
  if (table.header.empty()) throw std::runtime_error(path.string() + ": empty file, expected a header row");
  return table;
}

}  // namespace skillspace::reports
