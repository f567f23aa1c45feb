#pragma once
// Policies by name: the specs of `hhadp evaluate --policies` and `simulate --rule`.
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "common/policy.h"
#include "common/scenario.h"

namespace hhadp {

// Builds policies from specs "name" or "name:ARGUMENT" (e.g. "lcs", "schedule:s.csv",
// "adp:DIR"). Each family registers its prefixes with Register(); the standard set is
// assembled in trainer/policies/registry.h, so the CLI never needs to know them.
class PolicyFactory {
 public:
  // Makes a policy from the text after "name:" (empty when there is none).
  using MakeFn =
      std::function<std::unique_ptr<Policy>(const std::string& argument, const Scenario& scenario)>;

  // `usage` is shown in --help and errors, e.g. "adp:DIR  ADP value table in DIR".
  // Registering a name twice replaces the first (tests, overrides).
  void Register(const std::string& name, MakeFn make, std::string usage);
  bool Has(const std::string& name) const { return entries_.count(name) > 0; }
  // Throws InputError (one line, listing the known names) for an unknown name or
  // whatever the maker throws for a bad argument.
  std::unique_ptr<Policy> Make(const std::string& spec, const Scenario& scenario) const;
  std::vector<std::string> Usages() const;  // sorted by name

 private:
  struct Entry {
    MakeFn make;
    std::string usage;
  };
  std::map<std::string, Entry> entries_;
};

// Registers the rules (lcs, ics and the dynamic-brake rules, common/rule_policies.h) and
// schedule:FILE on `factory`.
void RegisterRulePolicies(PolicyFactory& factory);

}  // namespace hhadp
