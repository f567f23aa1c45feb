#pragma once
// Strict reading of TOML input files (scenarios, training files): every key must be
// known and of the right type, and every error is one line naming the file, the key
// and the bad value. Include only from .cpp files that link tomlplusplus.
#include <cstdint>
#include <limits>
#include <set>
#include <sstream>
#include <string>
#include <string_view>
#include <vector>

#include <fmt/format.h>
// toml++'s debug assertions abort on some malformed text (a table header such as "[[["
// or "[ =") that its parser reports as a parse error once they are compiled out
// (NDEBUG). A hostile scenario or run announcement must be an error in every build.
#ifndef TOML_ASSERT
#define TOML_ASSERT(expr) static_cast<void>(0)
#endif
#include <toml++/toml.h>

#include "common/error.h"

namespace hhadp {

// Parses TOML text; a syntax error becomes "<where>:<line>:<col>: TOML syntax error: ...".
toml::table ParseTomlText(const std::string& text, const std::string& where);

class StrictTomlTable {
 public:
  // `table` may be null (section absent: every read keeps its default).
  StrictTomlTable(const toml::table* table, std::string path, std::string where)
      : table_(table), path_(std::move(path)), where_(std::move(where)) {}

  bool present() const { return table_ != nullptr; }
  std::string key_path(std::string_view key) const {
    return path_.empty() ? std::string(key) : path_ + "." + std::string(key);
  }
  const std::string& where() const { return where_; }
  bool contains(std::string_view key) const { return table_ && table_->contains(key); }

  // Marks the key as known and returns its node (null if absent).
  const toml::node* node(std::string_view key) {
    seen_.insert(std::string(key));
    return table_ ? table_->get(key) : nullptr;
  }
  [[noreturn]] void type_error(std::string_view key, const toml::node& n,
                               const std::string& want) const;
  [[noreturn]] void missing(std::string_view key) const;

  void number(std::string_view key, double& out, bool required = false);
  template <class Int>
  void integer(std::string_view key, Int& out,
               std::int64_t lo = std::numeric_limits<std::int64_t>::min()) {
    const toml::node* n = node(key);
    if (!n) return;
    auto i = n->value_exact<int64_t>();
    if (!i) type_error(key, *n, "an integer");
    if (*i < lo) type_error(key, *n, fmt::format("an integer >= {}", lo));
    if (static_cast<long double>(*i) > static_cast<long double>(std::numeric_limits<Int>::max()) ||
        static_cast<long double>(*i) < static_cast<long double>(std::numeric_limits<Int>::min()))
      type_error(key, *n,
                 fmt::format("an integer in [{}, {}]", std::numeric_limits<Int>::min(),
                             std::numeric_limits<Int>::max()));
    out = static_cast<Int>(*i);
  }
  void boolean(std::string_view key, bool& out);
  void string(std::string_view key, std::string& out);
  void numbers(std::string_view key, std::vector<double>& out);
  // A string from a fixed list; its position, or -1 if the key is absent.
  int choice(std::string_view key, const std::vector<std::string>& names);
  // A sub-table (absent: a reader over nothing, or an error if required).
  StrictTomlTable sub(std::string_view key, bool required = false);
  // Throws on the first key that no read asked for.
  void finish() const;

 private:
  const toml::table* table_;
  std::string path_;
  std::string where_;
  std::set<std::string> seen_;
};

}  // namespace hhadp
