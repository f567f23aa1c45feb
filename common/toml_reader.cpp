#include "common/toml_reader.h"

namespace hhadp {

namespace {

// toml++ 3.3's whitespace lookup reaches __builtin_unreachable (undefined behaviour) for
// these code points; same formula as its is_non_ascii_horizontal_whitespace.
bool WhitespaceLookupMisses(char32_t c) {
  if (c <= 0xA0 || c >= 0xFEFF || c == 0x3000) return false;
  const std::uint64_t child = (static_cast<std::uint64_t>(c) - 0xA0) / 0x3FA;
  if ((1ull << child) & 0x7FFFFFFFFFFFF75Eull) return false;
  return child != 5 && child != 7;
}

// The code point of the UTF-8 sequence at s[i] (0 if malformed: toml++ reports those).
char32_t CodePointAt(const std::string& s, std::size_t i) {
  const auto b = [&](std::size_t k) { return static_cast<unsigned char>(s[k]); };
  const unsigned char c = b(i);
  const int len = c >= 0xF0 ? 4 : c >= 0xE0 ? 3 : c >= 0xC0 ? 2 : 0;
  if (len == 0 || i + len > s.size()) return 0;
  char32_t cp = c & (0x3F >> (len - 1));
  for (int k = 1; k < len; ++k) cp = (cp << 6) | (b(i + k) & 0x3F);
  return cp;
}

// toml++ asks whether a character is whitespace wherever it skips whitespace outside
// strings and comments, and after a backslash in a """ string; for some non-ASCII code
// points that is undefined behaviour. TOML allows non-ASCII text only inside strings and
// comments, so it is refused elsewhere before toml++ sees it, and after a """ string's
// backslash the code points toml++ cannot classify are refused.
void CheckTomlCharacters(const std::string& text, const std::string& where) {
  enum class In { kCode, kComment, kBasic, kLiteral, kMlBasic, kMlLiteral } in = In::kCode;
  std::size_t line = 1, col = 1;
  const auto fail = [&](const char* what) {
    throw InputError(fmt::format("{}:{}:{}: TOML syntax error: {}", where, line, col, what));
  };
  const auto at = [&](std::size_t i, const char* token) { return text.compare(i, 3, token) == 0; };
  const auto is_space = [](char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\n'; };
  bool continued = false;  // in a """ string, skipping the whitespace after a backslash
  const std::size_t n = text.size();
  for (std::size_t i = at(0, "\xEF\xBB\xBF") ? 3 : 0; i < n; ++i) {
    const char c = text[i];
    const bool ascii = static_cast<unsigned char>(c) < 0x80;
    const std::size_t skip =
        (c == '"' && at(i, "\"\"\"")) || (c == '\'' && at(i, "\'\'\'")) ? 2 : 0;
    switch (in) {
      case In::kCode:
        if (!ascii) fail("non-ASCII character outside a string or comment");
        if (c == '#') in = In::kComment;
        if (c == '"') in = skip ? In::kMlBasic : In::kBasic;
        if (c == '\'') in = skip ? In::kMlLiteral : In::kLiteral;
        i += skip, col += skip;
        break;
      case In::kComment:
        if (c == '\n') in = In::kCode;
        break;
      case In::kBasic:
        if (c == '\\' && i + 1 < n && text[i + 1] != '\n')
          ++i, ++col;
        else if (c == '"' || c == '\n')
          in = In::kCode;
        break;
      case In::kLiteral:
        if (c == '\'' || c == '\n') in = In::kCode;
        break;
      case In::kMlLiteral:
        if (c == '\'' && skip) in = In::kCode, i += skip, col += skip;
        break;
      case In::kMlBasic:
        if (continued) {
          if (is_space(c)) break;
          continued = false;
          if (!ascii && WhitespaceLookupMisses(CodePointAt(text, i)))
            fail("character after a line-ending backslash that this TOML reader cannot handle");
        }
        if (c == '\\' && i + 1 < n) {
          if (is_space(text[i + 1]))
            continued = true;
          else if (static_cast<unsigned char>(text[i + 1]) >= 0x80)
            fail("non-ASCII character after a backslash");
          else
            ++i, ++col;
        } else if (c == '"' && skip) {
          in = In::kCode, i += skip, col += skip;
        }
        break;
    }
    if (c == '\n')
      ++line, col = 1;
    else if ((static_cast<unsigned char>(c) & 0xC0) != 0x80)
      ++col;
  }
}

}  // namespace

toml::table ParseTomlText(const std::string& text, const std::string& where) {
  CheckTomlCharacters(text, where);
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
