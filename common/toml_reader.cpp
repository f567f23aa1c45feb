#include "common/toml_reader.h"

namespace hhadp {

toml::table ParseTomlText(const std::string& text, const std::string& where) {
  try {
    return toml::parse(text, where);
  } catch (const toml::parse_error& e) {
    throw InputError(fmt::format("{}:{}:{}: TOML syntax error: {}", where, e.source().begin.line,
                                 e.source().begin.column, e.description()));
  }
}

void StrictTomlTable::type_error(std::string_view key, const toml::node& n,
                                 const std::string& want) const {
  std::ostringstream os;
  n.visit([&os](const auto& v) { os << v; });
  throw InputError(fmt::format("{}: {} = {}: expected {}", where_, key_path(key), os.str(), want));
}

void StrictTomlTable::missing(std::string_view key) const {
  throw InputError(fmt::format("{}: missing required key '{}'", where_, key_path(key)));
}

void StrictTomlTable::number(std::string_view key, double& out, bool required) {
  const toml::node* n = node(key);
  if (!n) {
    if (required) missing(key);
    return;
  }
  if (auto v = n->value_exact<double>())
    out = *v;
  else if (auto i = n->value_exact<int64_t>())
    out = static_cast<double>(*i);
  else
    type_error(key, *n, "a number");
}

void StrictTomlTable::boolean(std::string_view key, bool& out) {
  const toml::node* n = node(key);
  if (!n) return;
  auto b = n->value_exact<bool>();
  if (!b) type_error(key, *n, "true or false");
  out = *b;
}

void StrictTomlTable::string(std::string_view key, std::string& out) {
  const toml::node* n = node(key);
  if (!n) return;
  auto s = n->value_exact<std::string>();
  if (!s) type_error(key, *n, "a string");
  out = *s;
}

void StrictTomlTable::numbers(std::string_view key, std::vector<double>& out) {
  const toml::node* n = node(key);
  if (!n) return;
  const toml::array* arr = n->as_array();
  if (!arr) type_error(key, *n, "an array of numbers");
  out.clear();
  for (const auto& e : *arr) {
    if (auto v = e.value_exact<double>())
      out.push_back(*v);
    else if (auto i = e.value_exact<int64_t>())
      out.push_back(static_cast<double>(*i));
    else
      type_error(key, *n, "an array of numbers");
  }
}

int StrictTomlTable::choice(std::string_view key, const std::vector<std::string>& names) {
  const toml::node* n = node(key);
  if (!n) return -1;
  auto s = n->value_exact<std::string>();
  std::string list;
  for (const auto& nm : names) list += (list.empty() ? "" : ", ") + ("\"" + nm + "\"");
  if (s)
    for (size_t i = 0; i < names.size(); ++i)
      if (*s == names[i]) return static_cast<int>(i);
  type_error(key, *n, "one of " + list);
}

StrictTomlTable StrictTomlTable::sub(std::string_view key, bool required) {
  const toml::node* n = node(key);
  if (!n) {
    if (required) missing(key);
    return StrictTomlTable(nullptr, key_path(key), where_);
  }
  if (!n->is_table()) type_error(key, *n, "a table");
  return StrictTomlTable(n->as_table(), key_path(key), where_);
}

void StrictTomlTable::finish() const {
  if (!table_) return;
  for (const auto& [k, v] : *table_)
    if (!seen_.count(std::string(k.str())))
      throw InputError(fmt::format("{}: unknown key '{}'", where_, key_path(k.str())));
}

}  // namespace hhadp
