#include "trainer/learning/table_io.h"

#include <cmath>
#include <cstring>
#include <fstream>
#include <sstream>

#include <fmt/format.h>
#include <hdf5.h>
#include <nlohmann/json.hpp>

#include "common/error.h"
#include "common/version.h"

namespace hhadp {

namespace {

bool EndsWith(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() &&
         s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

enum class Format { kHdf5, kCsv };
Format FormatOf(const std::string& path) {
  if (EndsWith(path, ".h5") || EndsWith(path, ".hdf5")) return Format::kHdf5;
  if (EndsWith(path, ".csv")) return Format::kCsv;
  throw InputError(fmt::format("{}: unknown table format (use .h5, .hdf5 or .csv)", path));
}

// ---------------------------------------------------------------- HDF5 helpers
// RAII for hid_t.
class Hid {
 public:
  using Closer = herr_t (*)(hid_t);
  Hid(hid_t id, Closer close) : id_(id), close_(close) {}
  ~Hid() {
    if (id_ >= 0) close_(id_);
  }
  Hid(const Hid&) = delete;
  Hid& operator=(const Hid&) = delete;
  hid_t get() const { return id_; }
  bool ok() const { return id_ >= 0; }

 private:
  hid_t id_;
  Closer close_;
};

struct H5Quiet {
  H5Quiet() { H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr); }
};

void Need(bool ok, const std::string& what) {
  if (!ok) throw InputError(what);
}

void WriteStringAttr(hid_t obj, const char* name, const std::string& value, const std::string& p) {
  Hid type(H5Tcopy(H5T_C_S1), H5Tclose);
  H5Tset_size(type.get(), std::max<size_t>(1, value.size()));
  H5Tset_strpad(type.get(), H5T_STR_NULLPAD);
  Hid space(H5Screate(H5S_SCALAR), H5Sclose);
  Hid attr(H5Acreate2(obj, name, type.get(), space.get(), H5P_DEFAULT, H5P_DEFAULT), H5Aclose);
  Need(attr.ok(), fmt::format("{}: cannot write attribute {}", p, name));
  const std::string padded = value.empty() ? std::string(1, '\0') : value;
  Need(H5Awrite(attr.get(), type.get(), padded.data()) >= 0,
       fmt::format("{}: cannot write attribute {}", p, name));
}

void WriteU64Attr(hid_t obj, const char* name, std::uint64_t value, const std::string& p) {
  Hid space(H5Screate(H5S_SCALAR), H5Sclose);
  Hid attr(H5Acreate2(obj, name, H5T_STD_U64LE, space.get(), H5P_DEFAULT, H5P_DEFAULT), H5Aclose);
  Need(attr.ok() && H5Awrite(attr.get(), H5T_NATIVE_UINT64, &value) >= 0,
       fmt::format("{}: cannot write attribute {}", p, name));
}

std::string ReadStringAttr(hid_t obj, const char* name, const std::string& p) {
  Need(H5Aexists(obj, name) > 0, fmt::format("{}: missing attribute '{}'", p, name));
  Hid attr(H5Aopen(obj, name, H5P_DEFAULT), H5Aclose);
  Need(attr.ok(), fmt::format("{}: cannot read attribute '{}' (corrupted file?)", p, name));
  Hid type(H5Aget_type(attr.get()), H5Tclose);
  Need(type.ok() && H5Tget_class(type.get()) == H5T_STRING && H5Tis_variable_str(type.get()) == 0,
       fmt::format("{}: attribute '{}' is not a fixed-length string", p, name));
  const size_t n = H5Tget_size(type.get());
  Need(n > 0 && n < (64u << 20), fmt::format("{}: attribute '{}' has a bad size", p, name));
  std::string buf(n, '\0');
  Hid mem(H5Tcopy(H5T_C_S1), H5Tclose);
  H5Tset_size(mem.get(), n);
  H5Tset_strpad(mem.get(), H5T_STR_NULLPAD);
  Need(H5Aread(attr.get(), mem.get(), buf.data()) >= 0,
       fmt::format("{}: cannot read attribute '{}' (corrupted file?)", p, name));
  const auto end = buf.find('\0');
  if (end != std::string::npos) buf.resize(end);
  return buf;
}

std::uint64_t ReadU64Attr(hid_t obj, const char* name, const std::string& p) {
  Need(H5Aexists(obj, name) > 0, fmt::format("{}: missing attribute '{}'", p, name));
  Hid attr(H5Aopen(obj, name, H5P_DEFAULT), H5Aclose);
  std::uint64_t v = 0;
  Need(attr.ok() && H5Aread(attr.get(), H5T_NATIVE_UINT64, &v) >= 0,
       fmt::format("{}: cannot read attribute '{}' (corrupted file?)", p, name));
  return v;
}

// Chunked 1-D dataset with the Fletcher-32 checksum filter, so corrupted data is
// detected on read instead of returning garbage.
template <class T>
void WriteDataset(hid_t loc, const char* name, hid_t file_type, hid_t mem_type,
                  const std::vector<T>& data, const std::string& unit, const std::string& p) {
  const hsize_t n = data.size();
  const hsize_t maxdims = H5S_UNLIMITED;
  Hid space(H5Screate_simple(1, &n, &maxdims), H5Sclose);
  Hid dcpl(H5Pcreate(H5P_DATASET_CREATE), H5Pclose);
  const hsize_t chunk = std::clamp<hsize_t>(n, 1, 1u << 16);
  H5Pset_chunk(dcpl.get(), 1, &chunk);
  H5Pset_fletcher32(dcpl.get());
  Hid ds(H5Dcreate2(loc, name, file_type, space.get(), H5P_DEFAULT, dcpl.get(), H5P_DEFAULT),
         H5Dclose);
  Need(ds.ok(), fmt::format("{}: cannot create dataset {}", p, name));
  if (n > 0)
    Need(H5Dwrite(ds.get(), mem_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, data.data()) >= 0,
         fmt::format("{}: cannot write dataset {}", p, name));
  if (!unit.empty()) WriteStringAttr(ds.get(), "unit", unit, p);
}

template <class T>
std::vector<T> ReadDataset(hid_t loc, const char* name, hid_t mem_type, const std::string& p) {
  Need(H5Lexists(loc, name, H5P_DEFAULT) > 0, fmt::format("{}: missing dataset '{}'", p, name));
  Hid ds(H5Dopen2(loc, name, H5P_DEFAULT), H5Dclose);
  Need(ds.ok(), fmt::format("{}: cannot open dataset '{}' (corrupted file?)", p, name));
  Hid space(H5Dget_space(ds.get()), H5Sclose);
  Need(space.ok() && H5Sget_simple_extent_ndims(space.get()) == 1,
       fmt::format("{}: dataset '{}' is not one-dimensional", p, name));
  hsize_t n = 0;
  H5Sget_simple_extent_dims(space.get(), &n, nullptr);
  Need(n < (1ull << 34), fmt::format("{}: dataset '{}' has an implausible size", p, name));
  std::vector<T> out(static_cast<size_t>(n));
  if (n > 0)
    Need(H5Dread(ds.get(), mem_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, out.data()) >= 0,
         fmt::format("{}: cannot read dataset '{}': checksum or read error (truncated or "
                     "corrupted file)",
                     p, name));
  return out;
}

void WriteHdf5(const std::string& path, const TableFile& f) {
  H5Quiet quiet;
  Hid fapl(H5Pcreate(H5P_FILE_ACCESS), H5Pclose);
  // New-style object headers carry metadata checksums.
  H5Pset_libver_bounds(fapl.get(), H5F_LIBVER_V110, H5F_LIBVER_LATEST);
  Hid file(H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, fapl.get()), H5Fclose);
  Need(file.ok(), fmt::format("{}: cannot create HDF5 file", path));
  const hid_t root = file.get();
  const TableMeta& m = f.meta;
  WriteStringAttr(root, "format", m.format, path);
  WriteU64Attr(root, "format_version", static_cast<std::uint64_t>(m.format_version), path);
  WriteStringAttr(root, "hhadp_version", m.hhadp_version, path);
  WriteStringAttr(root, "scenario_name", m.scenario_name, path);
  WriteStringAttr(root, "scenario_hash", m.scenario_hash, path);
  WriteStringAttr(root, "algorithm", m.algorithm, path);
  WriteStringAttr(root, "aggregation", m.aggregation_json, path);
  WriteStringAttr(root, "value_unit", "N^2", path);
  WriteU64Attr(root, "cells", m.cells, path);
  WriteU64Attr(root, "action_count", m.action_count, path);
  WriteU64Attr(root, "table_version", m.table_version, path);
  WriteU64Attr(root, "iterations", m.iterations, path);
  std::vector<std::uint64_t> cell;
  std::vector<double> value;
  std::vector<std::uint32_t> visits;
  for (const auto& e : f.entries) {
    cell.push_back(e.cell);
    value.push_back(e.value);
    visits.push_back(e.visits);
  }
  WriteDataset(root, "cell", H5T_STD_U64LE, H5T_NATIVE_UINT64, cell, "", path);
  WriteDataset(root, "value", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, value, "N^2", path);
  WriteDataset(root, "visits", H5T_STD_U32LE, H5T_NATIVE_UINT32, visits, "", path);
  // One dataset of bin edges per axis, in the axis unit (self-describing).
  Hid axes(H5Gcreate2(root, "axes", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), H5Gclose);
  Need(axes.ok(), fmt::format("{}: cannot create group axes", path));
  const auto agg = nlohmann::json::parse(m.aggregation_json);
  int k = 0;
  for (const auto& a : agg.at("axes")) {
    const std::string name = fmt::format("{:02d}_{}", k++, a.at("name").get<std::string>());
    const std::vector<double> edges = a.at("edges").get<std::vector<double>>();
    WriteDataset(axes.get(), name.c_str(), H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, edges,
                 a.at("unit").get<std::string>(), path);
    Hid ds(H5Dopen2(axes.get(), name.c_str(), H5P_DEFAULT), H5Dclose);
    WriteStringAttr(ds.get(), "feature", a.at("feature").get<std::string>(), path);
    WriteU64Attr(ds.get(), "bins", a.at("bins").get<std::uint64_t>(), path);
  }
  Need(H5Fflush(root, H5F_SCOPE_GLOBAL) >= 0, fmt::format("{}: cannot flush", path));
}

TableFile ReadHdf5(const std::string& path) {
  H5Quiet quiet;
  {
    std::ifstream probe(path, std::ios::binary);
    Need(static_cast<bool>(probe), fmt::format("{}: cannot open table file", path));
  }
  Need(H5Fis_hdf5(path.c_str()) > 0,
       fmt::format("{}: not an HDF5 file (truncated or corrupted?)", path));
  Hid file(H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT), H5Fclose);
  Need(file.ok(), fmt::format("{}: cannot open HDF5 file (truncated or corrupted)", path));
  const hid_t root = file.get();
  TableFile f;
  TableMeta& m = f.meta;
  m.format = ReadStringAttr(root, "format", path);
  Need(m.format == "hhadp-value-table",
       fmt::format("{}: format '{}' is not an hhadp value table", path, m.format));
  m.format_version = static_cast<int>(ReadU64Attr(root, "format_version", path));
  Need(m.format_version == 1,
       fmt::format("{}: table format version {} is not supported (1)", path, m.format_version));
  m.hhadp_version = ReadStringAttr(root, "hhadp_version", path);
  m.scenario_name = ReadStringAttr(root, "scenario_name", path);
  m.scenario_hash = ReadStringAttr(root, "scenario_hash", path);
  m.algorithm = ReadStringAttr(root, "algorithm", path);
  m.aggregation_json = ReadStringAttr(root, "aggregation", path);
  m.cells = ReadU64Attr(root, "cells", path);
  m.action_count = ReadU64Attr(root, "action_count", path);
  m.table_version = ReadU64Attr(root, "table_version", path);
  m.iterations = ReadU64Attr(root, "iterations", path);
  const auto cell = ReadDataset<std::uint64_t>(root, "cell", H5T_NATIVE_UINT64, path);
  const auto value = ReadDataset<double>(root, "value", H5T_NATIVE_DOUBLE, path);
  const auto visits = ReadDataset<std::uint32_t>(root, "visits", H5T_NATIVE_UINT32, path);
  Need(cell.size() == value.size() && cell.size() == visits.size(),
       fmt::format("{}: datasets cell/value/visits differ in length ({}/{}/{})", path, cell.size(),
                   value.size(), visits.size()));
  f.entries.reserve(cell.size());
  for (size_t i = 0; i < cell.size(); ++i) f.entries.push_back({cell[i], value[i], visits[i]});
  return f;
}

// ---------------------------------------------------------------- CSV
void WriteCsv(const std::string& path, const TableFile& f) {
  std::ofstream out(path);
  Need(static_cast<bool>(out), fmt::format("{}: cannot write table", path));
  const TableMeta& m = f.meta;
  out << "# " << m.format << "\n";
  out << "# format_version=" << m.format_version << "\n";
  out << "# hhadp_version=" << m.hhadp_version << "\n";
  out << "# scenario_name=" << m.scenario_name << "\n";
  out << "# scenario_hash=" << m.scenario_hash << "\n";
  out << "# algorithm=" << m.algorithm << "\n";
  out << "# cells=" << m.cells << "\n";
  out << "# action_count=" << m.action_count << "\n";
  out << "# table_version=" << m.table_version << "\n";
  out << "# iterations=" << m.iterations << "\n";
  out << "# aggregation=" << m.aggregation_json << "\n";
  // Derived columns: each axis's lower bin edge (its unit in the name) and the action.
  const auto agg = nlohmann::json::parse(m.aggregation_json);
  std::vector<std::vector<double>> edges;
  std::vector<std::uint64_t> stride;
  out << "cell,value_N2,visits";
  for (const auto& a : agg.at("axes")) {
    out << "," << a.at("name").get<std::string>() << "_" << a.at("unit").get<std::string>();
    edges.push_back(a.at("edges").get<std::vector<double>>());
  }
  if (m.action_count > 1) out << ",action";
  out << "\n";
  stride.assign(edges.size(), 1);
  for (size_t i = edges.size(); i-- > 1;) {
    const auto bins = agg.at("axes")[i].at("bins").get<std::uint64_t>();
    stride[i - 1] = stride[i] * bins;
  }
  for (const auto& e : f.entries) {
    out << e.cell << "," << fmt::format("{:.17g}", e.value) << "," << e.visits;
    std::uint64_t state = e.cell / std::max<std::uint64_t>(1, m.action_count);
    for (size_t i = 0; i < edges.size(); ++i) {
      const std::uint64_t b = state / stride[i];
      state %= stride[i];
      out << "," << fmt::format("{:g}", b < edges[i].size() ? edges[i][b] : NAN);
    }
    if (m.action_count > 1) out << "," << e.cell % m.action_count;
    out << "\n";
  }
  out << "# end rows=" << f.entries.size() << "\n";
  Need(static_cast<bool>(out), fmt::format("{}: write failed", path));
}

std::uint64_t ParseU64(const std::string& s, const std::string& where) {
  try {
    size_t used = 0;
    if (s.empty() || s[0] == '-') throw std::invalid_argument(s);
    const auto v = std::stoull(s, &used);
    if (used != s.size()) throw std::invalid_argument(s);
    return v;
  } catch (const std::exception&) {
    throw InputError(fmt::format("{}: '{}' is not a non-negative integer", where, s));
  }
}

double ParseDouble(const std::string& s, const std::string& where) {
  try {
    size_t used = 0;
    const double v = std::stod(s, &used);
    if (used != s.size()) throw std::invalid_argument(s);
    return v;
  } catch (const std::exception&) {
    throw InputError(fmt::format("{}: '{}' is not a number", where, s));
  }
}

TableFile ReadCsv(const std::string& path) {
  std::ifstream in(path);
  Need(static_cast<bool>(in), fmt::format("{}: cannot open table file", path));
  TableFile f;
  TableMeta& m = f.meta;
  std::string line;
  int no = 0;
  bool header = false, ended = false;
  std::uint64_t declared_rows = 0;
  bool first = true;
  while (std::getline(in, line)) {
    ++no;
    const std::string where = fmt::format("{}:{}", path, no);
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (ended) Need(line.empty(), fmt::format("{}: data after the end marker", where));
    if (line.rfind("# ", 0) == 0) {
      const std::string body = line.substr(2);
      if (first) {
        m.format = body;
        Need(body == "hhadp-value-table", fmt::format("{}: not an hhadp value table", where));
        first = false;
        continue;
      }
      if (body.rfind("end rows=", 0) == 0) {
        declared_rows = ParseU64(body.substr(9), where);
        ended = true;
        continue;
      }
      const auto eq = body.find('=');
      Need(eq != std::string::npos && !header, fmt::format("{}: unexpected comment line", where));
      const std::string key = body.substr(0, eq), val = body.substr(eq + 1);
      if (key == "format_version")
        m.format_version = static_cast<int>(ParseU64(val, where));
      else if (key == "hhadp_version")
        m.hhadp_version = val;
      else if (key == "scenario_name")
        m.scenario_name = val;
      else if (key == "scenario_hash")
        m.scenario_hash = val;
      else if (key == "algorithm")
        m.algorithm = val;
      else if (key == "cells")
        m.cells = ParseU64(val, where);
      else if (key == "action_count")
        m.action_count = ParseU64(val, where);
      else if (key == "table_version")
        m.table_version = ParseU64(val, where);
      else if (key == "iterations")
        m.iterations = ParseU64(val, where);
      else if (key == "aggregation")
        m.aggregation_json = val;
      else
        throw InputError(fmt::format("{}: unknown header key '{}'", where, key));
      continue;
    }
    Need(!first,
         fmt::format("{}: not an hhadp value table (missing '# hhadp-value-table')", where));
    if (!header) {
      Need(line.rfind("cell,value_N2,visits", 0) == 0,
           fmt::format("{}: expected the header 'cell,value_N2,visits,...'", where));
      header = true;
      continue;
    }
    std::stringstream ss(line);
    std::string c0, c1, c2;
    Need(std::getline(ss, c0, ',') && std::getline(ss, c1, ',') && std::getline(ss, c2, ','),
         fmt::format("{}: expected at least 3 columns (truncated or corrupted file?)", where));
    const std::uint64_t visits = ParseU64(c2, where + ": visits");
    Need(visits <= 0xffffffffull, fmt::format("{}: visits {} out of range", where, visits));
    f.entries.push_back({ParseU64(c0, where + ": cell"), ParseDouble(c1, where + ": value_N2"),
                         static_cast<std::uint32_t>(visits)});
  }
  Need(m.format_version == 1,
       fmt::format("{}: table format version {} is not supported (1)", path, m.format_version));
  Need(header && ended, fmt::format("{}: truncated table file (no end marker)", path));
  Need(declared_rows == f.entries.size(),
       fmt::format("{}: truncated table file ({} rows, the end marker says {})", path,
                   f.entries.size(), declared_rows));
  return f;
}

void Validate(const TableFile& f, const std::string& path) {
  const TableMeta& m = f.meta;
  Need(m.algorithm == "adp" || m.algorithm == "qlearning",
       fmt::format("{}: unknown algorithm '{}'", path, m.algorithm));
  Need(m.action_count >= 1, fmt::format("{}: action_count must be >= 1", path));
  try {
    const auto agg = nlohmann::json::parse(m.aggregation_json);
    Need(agg.contains("axes") && agg.at("axes").is_array(),
         fmt::format("{}: the aggregation description has no axes", path));
  } catch (const nlohmann::json::exception& e) {
    throw InputError(fmt::format("{}: bad aggregation description: {}", path, e.what()));
  }
  std::uint64_t last = 0;
  for (size_t i = 0; i < f.entries.size(); ++i) {
    const auto& e = f.entries[i];
    Need(e.cell < m.cells, fmt::format("{}: entry {}: cell {} outside the table of {} cells", path,
                                       i, e.cell, m.cells));
    Need(i == 0 || e.cell > last,
         fmt::format("{}: entry {}: cells not strictly ascending (corrupted file?)", path, i));
    Need(std::isfinite(e.value), fmt::format("{}: entry {}: value is not finite", path, i));
    last = e.cell;
  }
}

}  // namespace

TableFile MakeTableFile(const LearningProblem& problem, Algorithm algorithm,
                        const ValueTable& table, std::uint64_t iterations) {
  TableFile f;
  TableMeta& m = f.meta;
  m.hhadp_version = kVersion;
  m.scenario_name = problem.scenario().name;
  m.scenario_hash = problem.scenario().hash;
  m.algorithm = ToString(algorithm);
  m.aggregation_json = problem.aggregation().Signature(problem.scenario());
  m.cells = table.cells();
  m.action_count =
      algorithm == Algorithm::kAdp ? 1 : static_cast<std::uint64_t>(problem.action_count());
  m.table_version = table.version();
  m.iterations = iterations;
  table.Visited(f.entries);
  return f;
}

void WriteTableFile(const std::string& path, const TableFile& file) {
  if (FormatOf(path) == Format::kHdf5)
    WriteHdf5(path, file);
  else
    WriteCsv(path, file);
}

TableFile ReadTableFile(const std::string& path) {
  TableFile f = FormatOf(path) == Format::kHdf5 ? ReadHdf5(path) : ReadCsv(path);
  Validate(f, path);
  return f;
}

void CheckTableMatches(const TableFile& f, const LearningProblem& problem, Algorithm algorithm,
                       const std::string& where) {
  const TableMeta& m = f.meta;
  const Scenario& sc = problem.scenario();
  if (m.scenario_hash != sc.hash)
    throw InputError(fmt::format(
        "{}: the table was learned for scenario '{}' (hash {}), not for '{}' (hash {}); retrain "
        "or pass the matching scenario",
        where, m.scenario_name, m.scenario_hash.substr(0, 12), sc.name, sc.hash.substr(0, 12)));
  if (m.algorithm != ToString(algorithm))
    throw InputError(fmt::format("{}: the table holds '{}' values, expected '{}'", where,
                                 m.algorithm, ToString(algorithm)));
  const std::string sig = problem.aggregation().Signature(sc);
  if (m.aggregation_json != sig)
    throw InputError(fmt::format(
        "{}: the table's aggregation differs from the training configuration's\n  table:  {}\n  "
        "config: {}",
        where, m.aggregation_json.substr(0, 400), sig.substr(0, 400)));
  if (m.cells != TableCells(problem, algorithm))
    throw InputError(fmt::format("{}: the table has {} cells, the problem needs {}", where, m.cells,
                                 TableCells(problem, algorithm)));
}

std::unique_ptr<ValueTable> LoadTable(const std::string& path, const LearningProblem& problem,
                                      Algorithm algorithm, const TableOptions& options) {
  const TableFile f = ReadTableFile(path);
  CheckTableMatches(f, problem, algorithm, path);
  auto table = std::make_unique<ValueTable>(f.meta.cells, options);
  for (const auto& e : f.entries) table->Set(e.cell, e.value, e.visits);
  table->BumpVersion();
  return table;
}

}  // namespace hhadp
