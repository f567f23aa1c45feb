# hhadp::learning: what a table is learned from and how (docs/LEARNING.md).
add_library(hhadp_learning STATIC
  aggregation.cpp
  value_table.cpp
  learning_problem.cpp
  lookahead.cpp
  learner.cpp
  decision_memo.cpp
  exact_dp.cpp
  train_config.cpp
  table_io.cpp
)
add_library(hhadp::learning ALIAS hhadp_learning)
target_link_libraries(hhadp_learning PUBLIC hhadp::common nlohmann_json::nlohmann_json
                      PRIVATE hhadp_flags hhadp_toml hdf5::hdf5 OpenSSL::Crypto)
