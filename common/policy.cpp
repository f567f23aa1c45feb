#include "common/policy.h"

#include <cmath>
#include <fstream>
#include <sstream>

#include <fmt/format.h>

#include "common/error.h"

namespace hhadp {
namespace {

std::vector<std::string> SplitCsv(const std::string& line) {
  std::vector<std::string> out;
  std::stringstream ss(line);
  std::string cell;
  while (std::getline(ss, cell, ',')) {
    const auto b = cell.find_first_not_of(" \t\r");
    const auto e = cell.find_last_not_of(" \t\r");
    out.push_back(b == std::string::npos ? "" : cell.substr(b, e - b + 1));
  }
  return out;
}

double ParseNumber(const std::string& cell, const std::string& where) {
  try {
    size_t used = 0;
    const double v = std::stod(cell, &used);
    if (used != cell.size() || !std::isfinite(v)) throw std::invalid_argument(cell);
    return v;
  } catch (const std::exception&) {
    throw InputError(fmt::format("{}: '{}' is not a number", where, cell));
  }
}

}  // namespace

std::vector<NotchAction> LoadScheduleCsv(const std::string& path, const Scenario& sc) {
  std::ifstream in(path);
  if (!in) throw InputError(fmt::format("{}: cannot open schedule file", path));
  const int n = sc.train.groups();
  const double dt = sc.trip.decision_step_s;
  std::string line;
  if (!std::getline(in, line)) throw InputError(fmt::format("{}: empty schedule file", path));
  const auto header = SplitCsv(line);
  const bool one_column = header.size() == 2 && header[1] == "notch_kPa";
  if (header.empty() || header[0] != "time_s" ||
      (!one_column && header.size() != static_cast<size_t>(n) + 1))
    throw InputError(fmt::format(
        "{}:1: header must be 'time_s,notch_kPa' or 'time_s,notch_kPa_g1,...,notch_kPa_g{}'", path,
        n));
  struct Row {
    int epoch;
    NotchAction action;
  };
  std::vector<Row> rows;
  int line_no = 1;
  while (std::getline(in, line)) {
    ++line_no;
    if (line.find_first_not_of(" \t\r") == std::string::npos || line[0] == '#') continue;
    const auto cells = SplitCsv(line);
    const std::string where = fmt::format("{}:{}", path, line_no);
    if (cells.size() != header.size())
      throw InputError(
          fmt::format("{}: expected {} columns, found {}", where, header.size(), cells.size()));
    const double t = ParseNumber(cells[0], where + ": time_s");
    const double epochs = t / dt;
    if (t < 0 || std::abs(epochs - std::round(epochs)) > 1e-6)
      throw InputError(
          fmt::format("{}: time_s = {}: must be a non-negative multiple of the "
                      "decision step {} s",
                      where, t, dt));
    Row row{static_cast<int>(std::lround(epochs)), {}};
    if (!rows.empty() && row.epoch <= rows.back().epoch)
      throw InputError(fmt::format("{}: time_s = {}: rows must be in increasing time", where, t));
    for (int g = 0; g < n; ++g) {
      const std::string& cell = cells[one_column ? 1 : static_cast<size_t>(g) + 1];
      const double kPa = ParseNumber(cell, fmt::format("{}: group {}", where, g + 1));
      const auto& notches = sc.brake.notches_kPa;
      size_t k = 0;
      while (k < notches.size() && std::abs(notches[k] - kPa) > 1e-9) ++k;
      if (k == notches.size())
        throw InputError(fmt::format("{}: group {}: unknown notch {} kPa (scenario has {})", where,
                                     g + 1, kPa, fmt::join(notches, ", ")));
      row.action.notch[static_cast<size_t>(g)] = static_cast<std::uint8_t>(k);
    }
    rows.push_back(row);
  }
  if (rows.empty()) throw InputError(fmt::format("{}: schedule has no rows", path));
  if (rows.front().epoch != 0)
    throw InputError(fmt::format("{}: the first row must be at time_s = 0", path));
  std::vector<NotchAction> per_epoch(
      static_cast<size_t>(std::max(rows.back().epoch + 1, sc.epochs())));
  for (size_t r = 0; r < rows.size(); ++r) {
    const int until = r + 1 < rows.size() ? rows[r + 1].epoch : static_cast<int>(per_epoch.size());
    for (int e = rows[r].epoch; e < until; ++e) per_epoch[static_cast<size_t>(e)] = rows[r].action;
  }
  return per_epoch;
}

}  // namespace hhadp
