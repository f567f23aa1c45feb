#include "trainer/policies/policy_factory.h"

#include <filesystem>

#include <fmt/format.h>

#include "common/error.h"
#include "common/rule_policies.h"

namespace hhadp {

void PolicyFactory::Register(const std::string& name, MakeFn make, std::string usage) {
  HHADP_CHECK(
      !name.empty() && name.find(':') == std::string::npos && name.find(',') == std::string::npos,
      "policy name must be non-empty without ':' or ','");
  HHADP_CHECK(static_cast<bool>(make), "policy maker must be callable");
  entries_[name] = Entry{std::move(make), std::move(usage)};
}

std::unique_ptr<Policy> PolicyFactory::Make(const std::string& spec,
                                            const Scenario& scenario) const {
  const auto colon = spec.find(':');
  const std::string name = spec.substr(0, colon);
  const std::string argument = colon == std::string::npos ? "" : spec.substr(colon + 1);
  const auto it = entries_.find(name);
  if (it == entries_.end()) {
    std::string known;
    for (const auto& [n, e] : entries_) {
      if (!known.empty()) known += ", ";
      known += e.usage;
    }
    throw InputError(fmt::format("unknown policy '{}' (known: {})", spec, known));
  }
  auto policy = it->second.make(argument, scenario);
  HHADP_CHECK(policy != nullptr, "policy maker for '" + name + "' returned null");
  return policy;
}

std::vector<std::string> PolicyFactory::Usages() const {
  std::vector<std::string> out;
  for (const auto& [n, e] : entries_) out.push_back(e.usage);
  return out;
}

void RegisterRulePolicies(PolicyFactory& factory) {
  for (const auto& entry : kRuleKindNames) {
    const std::string name(entry.name);
    factory.Register(
        name,
        [name](const std::string& arg, const Scenario& sc) -> std::unique_ptr<Policy> {
          if (!arg.empty())
            throw InputError(fmt::format("policy '{}:{}': {} takes no argument", name, arg, name));
          return MakeRulePolicy(name, sc);
        },
        name);
  }
  factory.Register(
      "schedule",
      [](const std::string& file, const Scenario& sc) -> std::unique_ptr<Policy> {
        if (file.empty()) throw InputError("policy 'schedule': give schedule:FILE");
        if (!std::filesystem::is_regular_file(file))
          throw InputError(fmt::format("policy 'schedule:{}': no such file", file));
        return std::make_unique<SchedulePolicy>(LoadScheduleCsv(file, sc), "schedule");
      },
      "schedule:FILE");
}

}  // namespace hhadp
