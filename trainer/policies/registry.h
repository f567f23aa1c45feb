#pragma once
// The standard set of policies, assembled here and nowhere else: the rules and
// schedule:FILE (policy_factory.h), the learned tables (table_policy.h) and the rollouts
// over them (rollout_policy.h). The CLI and the tests build theirs from it.
#include "trainer/policies/policy_factory.h"

namespace hhadp {

PolicyFactory StandardPolicies();

}  // namespace hhadp
