#pragma once
// The TOML reader and writer of the field lists of common/name_value.h. The reader is
// strict (every key known and of the right type, one line per error naming the file,
// the key and the value); the writer builds a toml++ table, so names, strings and
// numbers (inf and nan included) are quoted and escaped by the library and read back
// exactly. Include only from .cpp files that link tomlplusplus.
#include <cstdint>
#include <limits>
#include <string>
#include <type_traits>
#include <vector>

#include "common/enum_names.h"
#include "common/json_archive.h"
#include "common/name_value.h"
#include "common/toml_reader.h"
#include "common/track.h"

namespace hhadp {

class TomlReadArchive {
 public:
  explicit TomlReadArchive(StrictTomlTable table) : t_(std::move(table)) {}

  template <class T>
  void Visit(const NameValue<T>& nv) {
    if (nv.required && !t_.contains(nv.name)) t_.missing(nv.name);
    T& v = *nv.value;
    if constexpr (std::is_same_v<T, bool>) {
      t_.boolean(nv.name, v);
    } else if constexpr (NamedEnum<T>) {
      const std::vector<std::string> names = EnumNameList<T>();
      const int k = t_.choice(nv.name, names);
      if (k >= 0) v = *FromString<T>(names[static_cast<size_t>(k)]);
    } else if constexpr (std::is_integral_v<T>) {
      t_.integer(nv.name, v);
    } else if constexpr (std::is_floating_point_v<T>) {
      t_.number(nv.name, v);
    } else if constexpr (std::is_same_v<T, std::string>) {
      t_.string(nv.name, v);
    } else if constexpr (std::is_same_v<T, std::vector<double>>) {
      t_.numbers(nv.name, v);
    } else {
      Section(
          nv.name, [&v](TomlReadArchive* a) { v.Serialize(a); }, nv.required);
    }
  }
  template <class Fn>
  void Section(const char* name, Fn&& fn, bool required = false) {
    TomlReadArchive sub(t_.sub(name, required));
    fn(&sub);
    sub.Finish();
  }
  void VisitSections(const char* name, std::vector<TrackSection>* rows, const char* value_key,
                     double scale_to_file, bool required);
  // Throws on the first key of this table that no Visit asked for.
  void Finish() const { t_.finish(); }

 private:
  StrictTomlTable t_;
};

class TomlWriteArchive {
 public:
  explicit TomlWriteArchive(toml::table* out) : out_(out) {}

  template <class T>
  void Visit(const NameValue<T>& nv) {
    const T& v = *nv.value;
    if constexpr (std::is_same_v<T, bool> || std::is_floating_point_v<T> ||
                  std::is_same_v<T, std::string>) {
      out_->insert_or_assign(nv.name, v);
    } else if constexpr (NamedEnum<T>) {
      out_->insert_or_assign(nv.name, std::string(ToString(v)));
    } else if constexpr (std::is_integral_v<T>) {
      out_->insert_or_assign(nv.name, Int64(nv.name, v));
    } else if constexpr (std::is_same_v<T, std::vector<double>>) {
      toml::array arr;
      for (double x : v) arr.push_back(x);
      out_->insert_or_assign(nv.name, std::move(arr));
    } else {
      Section(nv.name, [&v](TomlWriteArchive* a) { Mutable(v).Serialize(a); });
    }
  }
  template <class Fn>
  void Section(const char* name, Fn&& fn, bool /*required*/ = false) {
    toml::table sub;
    TomlWriteArchive a(&sub);
    fn(&a);
    out_->insert_or_assign(name, std::move(sub));
  }
  void VisitSections(const char* name, std::vector<TrackSection>* rows, const char* value_key,
                     double scale_to_file, bool required);

 private:
  template <class Int>
  static std::int64_t Int64(const char* name, Int v) {
    if constexpr (std::is_unsigned_v<Int> && sizeof(Int) >= sizeof(std::int64_t))
      if (v > static_cast<Int>(std::numeric_limits<std::int64_t>::max()))
        throw InputError(fmt::format("{} = {}: TOML integers stop at 2^63 - 1", name, v));
    return static_cast<std::int64_t>(v);
  }

  toml::table* out_;
};

// TOML text of every field of `value`.
std::string TomlText(const toml::table& table);
template <class T>
std::string FieldsToToml(const T& value) {
  toml::table t;
  TomlWriteArchive a(&t);
  Mutable(value).Serialize(&a);
  return TomlText(t);
}

// Reads TOML text into `value`, whose fields keep their values where a key is absent.
template <class T>
void FieldsFromToml(const std::string& text, const std::string& where, T* value) {
  const toml::table root = ParseTomlText(text, where);
  TomlReadArchive a(StrictTomlTable(&root, "", where));
  value->Serialize(&a);
  a.Finish();
}

}  // namespace hhadp
