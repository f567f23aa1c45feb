add_library(hhadp_trainer STATIC
  rule_policies.cpp
  rule_tuning.cpp
  evaluation.cpp
  aggregation.cpp
  value_table.cpp
  learning_problem.cpp
  lookahead.cpp
  learner.cpp
  decision_memo.cpp
  exact_dp.cpp
  lease_book.cpp
  coordinator.cpp
  checkpoint.cpp
  path_schedule.cpp
  table_sync.cpp
  convergence.cpp
  greedy_check.cpp
  train_config.cpp
  table_io.cpp
  table_policy.cpp
  rollout_policy.cpp
)
add_library(hhadp::trainer ALIAS hhadp_trainer)
target_link_libraries(hhadp_trainer PUBLIC hhadp::common hhadp::transport nlohmann_json::nlohmann_json
                      PRIVATE hhadp_flags hhadp_toml hdf5::hdf5 OpenSSL::Crypto)
