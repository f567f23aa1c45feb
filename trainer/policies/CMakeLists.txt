# hhadp::policies: policies by name, learned tables and rollouts as policies, Monte
# Carlo evaluation, rule tuning, greedy checks and the convergence test.
add_library(hhadp_policies STATIC
  policy_factory.cpp
  registry.cpp
  table_policy.cpp
  rollout_policy.cpp
  evaluation.cpp
  rule_tuning.cpp
  greedy_check.cpp
  convergence.cpp
)
add_library(hhadp::policies ALIAS hhadp_policies)
target_link_libraries(hhadp_policies PUBLIC hhadp::learning hhadp::common
                      PRIVATE hhadp_flags)
