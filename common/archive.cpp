// Non-template parts of the archives of common/json_archive.h and common/toml_archive.h.
#include <sstream>

#include "common/json_archive.h"
#include "common/toml_archive.h"

namespace hhadp {

double ToFileUnits(double value_si, double scale) {
  if (scale == 1.0) return value_si;
  return std::stod(fmt::format("{:.15g}", value_si * scale));
}

std::string TomlText(const toml::table& table) {
  std::ostringstream os;
  os << toml::toml_formatter(table);
  os << '\n';
  return os.str();
}

void TomlReadArchive::VisitSections(const char* name, std::vector<TrackSection>* rows,
                                    const char* value_key, double scale_to_file, bool required) {
  const toml::node* n = t_.node(name);
  if (!n) {
    if (required) t_.missing(name);
    return;
  }
  const toml::array* arr = n->as_array();
  if (!arr) t_.type_error(name, *n, "an array of tables");
  rows->clear();
  for (size_t i = 0; i < arr->size(); ++i) {
    const toml::node& e = *arr->get(i);
    const std::string item = fmt::format("{}[{}]", t_.key_path(name), i);
    if (!e.is_table())
      throw InputError(fmt::format("{}: {}: expected a table {{from_m, to_m, {}}}", t_.where(),
                                   item, value_key));
    StrictTomlTable row(e.as_table(), item, t_.where());
    TrackSection sec;
    row.number("from_m", sec.from_m, true);
    row.number("to_m", sec.to_m, true);
    row.number(value_key, sec.value, true);
    sec.value /= scale_to_file;
    row.finish();
    rows->push_back(sec);
  }
}

void TomlWriteArchive::VisitSections(const char* name, std::vector<TrackSection>* rows,
                                     const char* value_key, double scale_to_file,
                                     bool /*required*/) {
  toml::array arr;
  for (const TrackSection& s : *rows) {
    toml::table row;
    row.insert_or_assign("from_m", s.from_m);
    row.insert_or_assign("to_m", s.to_m);
    row.insert_or_assign(value_key, ToFileUnits(s.value, scale_to_file));
    arr.push_back(std::move(row));
  }
  out_->insert_or_assign(name, std::move(arr));
}

}  // namespace hhadp
