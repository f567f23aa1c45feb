#pragma once
// The JSON writer of the field lists of common/name_value.h: dry-run output,
// summary.json sections, checkpoints. Keys in Serialize order; enums by name;
// track tables as arrays of {from_m, to_m, <value key>} in the file's units.
#include <string>
#include <type_traits>
#include <vector>

#include <nlohmann/json.hpp>

#include "common/enum_names.h"
#include "common/name_value.h"
#include "common/track.h"

namespace hhadp {

// A value converted to file units, rounded to 15 significant digits so that the
// written number reads back to the same SI double (km/h 80 -> m/s -> km/h 80).
double ToFileUnits(double value_si, double scale);

class JsonWriteArchive {
 public:
  explicit JsonWriteArchive(nlohmann::ordered_json* out) : out_(out) {
    if (!out_->is_object()) *out_ = nlohmann::ordered_json::object();
  }

  template <class T>
  void Visit(const NameValue<T>& nv) {
    (*out_)[nv.name] = Value(*nv.value);
  }
  template <class Fn>
  void Section(const char* name, Fn&& fn, bool /*required*/ = false) {
    nlohmann::ordered_json sub = nlohmann::ordered_json::object();
    JsonWriteArchive a(&sub);
    fn(&a);
    (*out_)[name] = std::move(sub);
  }
  void VisitSections(const char* name, std::vector<TrackSection>* rows, const char* value_key,
                     double scale_to_file, bool /*required*/) {
    nlohmann::ordered_json arr = nlohmann::ordered_json::array();
    for (const TrackSection& s : *rows)
      arr.push_back({{"from_m", s.from_m},
                     {"to_m", s.to_m},
                     {value_key, ToFileUnits(s.value, scale_to_file)}});
    (*out_)[name] = std::move(arr);
  }

 private:
  template <class T>
  static nlohmann::ordered_json Value(const T& v) {
    if constexpr (NamedEnum<T>) {
      return std::string(ToString(v));
    } else if constexpr (requires(T & t, JsonWriteArchive * a) { t.Serialize(a); }) {
      nlohmann::ordered_json sub = nlohmann::ordered_json::object();
      JsonWriteArchive a(&sub);
      Mutable(v).Serialize(&a);
      return sub;
    } else {
      return nlohmann::ordered_json(v);  // numbers, strings, vectors, maps
    }
  }

  nlohmann::ordered_json* out_;
};

// Every field of `value` (a struct with Serialize) as a JSON object.
template <class T>
nlohmann::ordered_json FieldsToJson(const T& value) {
  nlohmann::ordered_json j = nlohmann::ordered_json::object();
  JsonWriteArchive a(&j);
  Mutable(value).Serialize(&a);
  return j;
}

}  // namespace hhadp
