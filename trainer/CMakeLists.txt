add_library(hhadp_trainer STATIC
  rule_policies.cpp
)
add_library(hhadp::trainer ALIAS hhadp_trainer)
target_link_libraries(hhadp_trainer PUBLIC hhadp::common PRIVATE hhadp_flags)
