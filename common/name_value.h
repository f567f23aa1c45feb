#pragma once
// One field list per config struct (the pattern of Drake's Serialize(Archive*) with
// DRAKE_NVP): a struct lists its file keys once, in
//
//   template <class Archive>
//   void Serialize(Archive* a) {
//     a->Visit(HHADP_NVP(iterations));               // key "iterations"
//     a->Visit(MakeNameValue("lookahead", &enabled)); // key other than the member
//   }
//
// and every archive walks that list: the strict TOML reader (common/toml_archive.h),
// the TOML writer (files and the run announcement) and the JSON writer (dry-run,
// summaries; common/json_archive.h). A member that is itself such a struct is a TOML
// table; Section() groups fields of several structs under one table; a NamedEnum
// (common/enum_names.h) is read and written by name.
namespace hhadp {

template <class T>
struct NameValue {
  const char* name;
  T* value;
  bool required = false;  // readers: a missing key is an error
  const char* doc = "";   // one line for --help, where the field is also a flag
};

template <class T>
constexpr NameValue<T> MakeNameValue(const char* name, T* value, bool required = false) {
  return NameValue<T>{name, value, required};
}

#define HHADP_NVP(member) ::hhadp::MakeNameValue(#member, &(member))

// The field with its --help line: a->Visit(Doc(HHADP_NVP(round_paths), "Sync: ..."));
template <class T>
constexpr NameValue<T> Doc(NameValue<T> nv, const char* doc) {
  nv.doc = doc;
  return nv;
}

// For writers, which walk a const object through the same (non-const) Serialize.
template <class T>
T& Mutable(const T& value) {
  return const_cast<T&>(value);
}

}  // namespace hhadp
