#include "report/csv_table.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>

#include <fmt/format.h>

#include "common/error.h"

namespace hhadp::report {
namespace {

std::vector<std::string> SplitLine(const std::string& line) {
  std::vector<std::string> out;
  size_t begin = 0;
  while (true) {
    const size_t comma = line.find(',', begin);
    std::string cell = line.substr(begin, comma - begin);
    const auto b = cell.find_first_not_of(" \t\r");
    const auto e = cell.find_last_not_of(" \t\r");
    out.push_back(b == std::string::npos ? "" : cell.substr(b, e - b + 1));
    if (comma == std::string::npos) return out;
    begin = comma + 1;
  }
}

bool Blank(const std::string& line) {
  return line.find_first_not_of(" \t\r") == std::string::npos;
}

}  // namespace

int CsvTable::Column(const std::string& name) const {
  const auto it = std::find(header.begin(), header.end(), name);
  return it == header.end() ? -1 : static_cast<int>(it - header.begin());
}

std::vector<double> CsvTable::Numbers(const std::string& name) const {
  const int c = Column(name);
  if (c < 0) throw InputError(fmt::format("{}: no column '{}'", source, name));
  std::vector<double> out;
  out.reserve(cells.size());
  for (size_t r = 0; r < cells.size(); ++r) {
    const std::string& cell = cells[r][static_cast<size_t>(c)];
    size_t used = 0;
    double v = NAN;
    try {
      v = std::stod(cell, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used == 0 || used != cell.size())
      throw InputError(
          fmt::format("{}: row {}, column '{}': '{}' is not a number", source, r + 2, name, cell));
    out.push_back(v);
  }
  return out;
}

std::vector<std::string> CsvTable::Strings(const std::string& name) const {
  const int c = Column(name);
  if (c < 0) throw InputError(fmt::format("{}: no column '{}'", source, name));
  std::vector<std::string> out;
  for (const auto& row : cells) out.push_back(row[static_cast<size_t>(c)]);
  return out;
}

std::vector<std::string> CsvTable::Indexed(const std::string& prefix) const {
  std::vector<std::pair<long, std::string>> found;
  for (const auto& h : header) {
    if (h.size() <= prefix.size() || h.compare(0, prefix.size(), prefix) != 0) continue;
    const std::string digits = h.substr(prefix.size());
    if (!std::all_of(digits.begin(), digits.end(), [](char ch) { return ch >= '0' && ch <= '9'; }))
      continue;
    found.emplace_back(std::stol(digits), h);
  }
  std::sort(found.begin(), found.end());
  std::vector<std::string> out;
  for (auto& [k, h] : found) out.push_back(std::move(h));
  return out;
}

CsvTable ParseCsv(const std::string& text, const std::string& source) {
  CsvTable t;
  t.source = source;
  std::istringstream in(text);
  std::string line;
  int line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    if (Blank(line) || line[line.find_first_not_of(" \t")] == '#') continue;
    std::vector<std::string> cells = SplitLine(line);
    if (t.header.empty()) {
      t.header = std::move(cells);
      continue;
    }
    if (cells.size() != t.header.size())
      throw InputError(fmt::format("{}:{}: {} cells, header has {}", source, line_no, cells.size(),
                                   t.header.size()));
    t.cells.push_back(std::move(cells));
  }
  if (t.header.empty()) throw InputError(fmt::format("{}: empty CSV (no header line)", source));
  return t;
}

CsvTable ReadCsv(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(fmt::format("{}: cannot read", path));
  std::ostringstream text;
  text << in.rdbuf();
  return ParseCsv(text.str(), path);
}

}  // namespace hhadp::report
