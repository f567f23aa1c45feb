#include "common/fault_injection.h"

#include <charconv>
#include <cstdlib>
#include <set>
#include <vector>

#include <fmt/format.h>

#include "common/error.h"
#include "common/progress.h"

namespace hhadp {
namespace {

// Every field of a FaultInjection with its key (the one list: Serialize).
struct Fields {
  std::vector<std::pair<std::string_view, std::uint64_t*>> all;
  template <class T>
  void Visit(const NameValue<T>& nv) {
    all.emplace_back(nv.name, nv.value);
  }
};

Fields FieldsOf(FaultInjection& f) {
  Fields v;
  f.Serialize(&v);
  return v;
}

[[noreturn]] void Malformed(std::string_view item, std::string_view why) {
  throw InputError(fmt::format("{}: '{}': {}", kFaultInjectionVariable, item, why));
}

}  // namespace

std::string FaultInjection::ToString() const {
  std::string out;
  for (const auto& [key, value] : FieldsOf(Mutable(*this)).all)
    if (*value) out += fmt::format("{}{}={}", out.empty() ? "" : ",", key, *value);
  return out;
}

FaultInjection ParseFaultInjection(std::string_view text) {
  FaultInjection f;
  const Fields fields = FieldsOf(f);
  std::set<std::string_view> seen;
  for (std::size_t start = 0; !text.empty();) {
    const std::size_t comma = text.find(',', start);
    const std::string_view item =
        text.substr(start, comma == std::string_view::npos ? comma : comma - start);
    const std::size_t eq = item.find('=');
    if (eq == std::string_view::npos) Malformed(item, "not key=value");
    const std::string_view key = item.substr(0, eq), value = item.substr(eq + 1);
    std::uint64_t* target = nullptr;
    std::string keys;
    for (const auto& [k, v] : fields.all) {
      if (k == key) target = v;
      keys += fmt::format("{}{}", keys.empty() ? "" : ", ", k);
    }
    if (!target) Malformed(item, fmt::format("unknown key (known: {})", keys));
    if (!seen.insert(key).second) Malformed(item, "key given twice");
    const auto r = std::from_chars(value.data(), value.data() + value.size(), *target);
    if (value.empty() || r.ec != std::errc() || r.ptr != value.data() + value.size())
      Malformed(item, "the value must be a whole number");
    if (comma == std::string_view::npos) break;
    start = comma + 1;
  }
  return f;
}

FaultInjection FaultInjectionFromEnvironment(std::string_view source) {
  const char* text = std::getenv(std::string(kFaultInjectionVariable).c_str());
  if (!text) return {};
  const FaultInjection f = ParseFaultInjection(text);
  if (f.any())
    logging::Event(
        "warn", source, "fault_injection",
        fmt::format("test fault injection active ({}): {}", kFaultInjectionVariable, f.ToString()),
        {{"faults", f.ToString()}});
  return f;
}

}  // namespace hhadp
