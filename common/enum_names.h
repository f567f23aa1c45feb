#pragma once
// Enum <-> string pairs, one list per enum (the pattern of Ceres' types.h). An enum
// takes part by declaring, in its own namespace, the table and a lookup found by ADL:
//
//   inline constexpr EnumNameTable<Algorithm, 2> kAlgorithmNames{{
//       {Algorithm::kAdp, "adp"}, {Algorithm::kQLearning, "qlearning"}}};
//   constexpr const auto& EnumNames(Algorithm) { return kAlgorithmNames; }
//
// Files and flags are read by name, never by position: reordering an enum cannot
// change what a file means.
#include <array>
#include <cstddef>
#include <optional>
#include <string>
#include <string_view>
#include <type_traits>
#include <vector>

namespace hhadp {

template <class E>
struct EnumName {
  E value;
  std::string_view name;
};

template <class E, std::size_t N>
using EnumNameTable = std::array<EnumName<E>, N>;

template <class E>
concept NamedEnum = std::is_enum_v<E> && requires(E e) {
  EnumNames(e);
};

// True when entry i of `table` names the enum value i: the table can index an array
// by value (static_assert it where one does).
template <class E, std::size_t N>
constexpr bool InValueOrder(const EnumNameTable<E, N>& table) {
  for (std::size_t i = 0; i < N; ++i)
    if (static_cast<std::size_t>(table[i].value) != i) return false;
  return true;
}

// The name of `e`; "?" for a value missing from its table (a programming error).
template <NamedEnum E>
constexpr std::string_view ToString(E e) {
  for (const auto& p : EnumNames(e))
    if (p.value == e) return p.name;
  return "?";
}

// The value named `s`, or nothing.
template <NamedEnum E>
constexpr std::optional<E> FromString(std::string_view s) {
  for (const auto& p : EnumNames(E{}))
    if (p.name == s) return p.value;
  return std::nullopt;
}

// Every name of E, in table order (for --help and error messages).
template <NamedEnum E>
std::vector<std::string> EnumNameList() {
  std::vector<std::string> out;
  for (const auto& p : EnumNames(E{})) out.emplace_back(p.name);
  return out;
}

}  // namespace hhadp
