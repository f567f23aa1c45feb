#include "trainer/policies/registry.h"

#include "trainer/policies/rollout_policy.h"
#include "trainer/policies/table_policy.h"

namespace hhadp {

PolicyFactory StandardPolicies() {
  PolicyFactory factory;
  RegisterRulePolicies(factory);     // lcs, ics, the dynamic-brake rules, schedule:FILE
  RegisterTablePolicies(factory);    // adp:DIR, q:DIR
  RegisterRolloutPolicies(factory);  // rollout[_rule][_full]:DIR
  return factory;
}

}  // namespace hhadp
