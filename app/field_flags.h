#pragma once
// Command-line flags from an options struct's field list (common/name_value.h): field
// `round_paths` becomes --round-paths, with the field's Doc() as its help; a bool
// field becomes --name / --no-name; an enum takes its names. Values are kept as given
// and applied after parsing (ApplyTo), so a preset applied first (e.g. the loopback
// settings of `train --workers N`) stays below the flags: defaults < presets < flags.
// AppendFlags turns a struct back into its flags.
#include <charconv>
#include <map>
#include <memory>
#include <string>
#include <type_traits>
#include <vector>

#include <fmt/format.h>
#include <CLI/CLI.hpp>

#include "common/enum_names.h"
#include "common/error.h"
#include "common/name_value.h"

namespace hhadp::cli {

inline std::string FlagName(const char* field) {
  std::string s = field;
  for (char& c : s)
    if (c == '_') c = '-';
  return "--" + s;
}

template <class S>
class FieldFlags {
 public:
  // Adds a flag for every field of S to `sub`, in help group `group`; the defaults
  // shown are those of `defaults`.
  FieldFlags(CLI::App* sub, const S& defaults, const std::string& group)
      : given_(std::make_shared<std::map<std::string, std::string>>()) {
    Register r{sub, group, given_};
    Mutable(defaults).Serialize(&r);
  }

  // Assigns the fields given on the command line. Throws InputError for a value that
  // does not fit the field.
  void ApplyTo(S* target) const {
    Apply a{*given_};
    target->Serialize(&a);
  }
  bool given(const std::string& field) const { return given_->count(field) > 0; }
  // The flags given on the command line, as typed (--round-paths), in field-name order.
  std::vector<std::string> GivenFlags() const {
    std::vector<std::string> out;
    for (const auto& [field, value] : *given_) out.push_back(FlagName(field.c_str()));
    return out;
  }

 private:
  using Given = std::shared_ptr<std::map<std::string, std::string>>;

  struct Register {
    CLI::App* sub;
    std::string group;
    Given given;
    template <class T>
    void Visit(const NameValue<T>& nv) {
      const std::string key = nv.name;
      const std::string flag = FlagName(nv.name);
      Given g = given;
      if constexpr (std::is_same_v<T, bool>) {
        sub->add_flag_function(
               flag + ",!--no-" + flag.substr(2),
               [g, key](std::int64_t n) { (*g)[key] = n > 0 ? "true" : "false"; },
               fmt::format("{} (default {})", nv.doc, *nv.value ? "on" : "off"))
            ->group(group);
      } else if constexpr (NamedEnum<T>) {
        sub->add_option_function<std::string>(
               flag, [g, key](const std::string& v) { (*g)[key] = v; },
               fmt::format("{} (default {})", nv.doc, ToString(*nv.value)))
            ->check(CLI::IsMember(EnumNameList<T>()))
            ->group(group);
      } else if constexpr (std::is_arithmetic_v<T>) {
        sub->add_option_function<T>(
               flag, [g, key](const T& v) { (*g)[key] = fmt::format("{}", v); },
               fmt::format("{} (default {})", nv.doc, *nv.value))
            ->group(group);
      } else {
        static_assert(std::is_same_v<T, std::string>, "flags for numbers, strings, enums, bools");
        sub->add_option_function<std::string>(
               flag, [g, key](const std::string& v) { (*g)[key] = v; }, nv.doc)
            ->group(group);
      }
    }
  };

  struct Apply {
    const std::map<std::string, std::string>& given;
    template <class T>
    void Visit(const NameValue<T>& nv) {
      const auto it = given.find(nv.name);
      if (it == given.end()) return;
      const std::string& v = it->second;
      auto bad = [&] {
        throw InputError(fmt::format("{} {}: not a valid value", FlagName(nv.name), v));
      };
      if constexpr (std::is_same_v<T, bool>) {
        *nv.value = v == "true";
      } else if constexpr (NamedEnum<T>) {
        const auto e = FromString<T>(v);
        if (!e) bad();
        *nv.value = *e;
      } else if constexpr (std::is_integral_v<T>) {
        const auto r = std::from_chars(v.data(), v.data() + v.size(), *nv.value);
        if (r.ec != std::errc() || r.ptr != v.data() + v.size()) bad();
      } else if constexpr (std::is_floating_point_v<T>) {
        try {
          *nv.value = std::stod(v);
        } catch (const std::exception&) {
          bad();
        }
      } else {
        *nv.value = v;
      }
    }
  };

  Given given_;
};

namespace field_flags_internal {
struct ToArgv {
  std::vector<std::string>* out;
  template <class T>
  void Visit(const NameValue<T>& nv) {
    const std::string flag = FlagName(nv.name);
    const T& v = *nv.value;
    if constexpr (std::is_same_v<T, bool>) {
      out->push_back(v ? flag : "--no-" + flag.substr(2));
    } else if constexpr (NamedEnum<T>) {
      out->insert(out->end(), {flag, std::string(ToString(v))});
    } else if constexpr (std::is_arithmetic_v<T>) {
      out->insert(out->end(), {flag, fmt::format("{}", v)});
    } else if (!v.empty()) {
      out->insert(out->end(), {flag, v});
    }
  }
};
}  // namespace field_flags_internal

// Appends every field of `value` as the flags that set it, the inverse of FieldFlags
// (the command line of a local worker process).
template <class S>
void AppendFlags(const S& value, std::vector<std::string>& argv) {
  field_flags_internal::ToArgv a{&argv};
  Mutable(value).Serialize(&a);
}

}  // namespace hhadp::cli
