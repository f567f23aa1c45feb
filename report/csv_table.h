#pragma once
// A small reader for the CSV files hhadp writes (header line, comma-separated
// cells, '#' comment lines), used by plots and reports.
#include <string>
#include <vector>

namespace hhadp::report {

struct CsvTable {
  std::string source;  // file name (or label) used in error messages
  std::vector<std::string> header;
  std::vector<std::vector<std::string>> cells;  // rows × header.size()

  size_t rows() const { return cells.size(); }
  int Column(const std::string& name) const;  // -1 when absent
  bool Has(const std::string& name) const { return Column(name) >= 0; }
  // Throws InputError naming the file, line and column when a cell is not a number
  // or the column is missing.
  std::vector<double> Numbers(const std::string& name) const;
  std::vector<std::string> Strings(const std::string& name) const;
  // Column names starting with `prefix` followed by digits, in numeric order
  // ("speed_kmh_g" -> speed_kmh_g1, speed_kmh_g2, ..., speed_kmh_g10).
  std::vector<std::string> Indexed(const std::string& prefix) const;
};

CsvTable ParseCsv(const std::string& text, const std::string& source);
CsvTable ReadCsv(const std::string& path);  // InputError if unreadable or ragged

}  // namespace hhadp::report
