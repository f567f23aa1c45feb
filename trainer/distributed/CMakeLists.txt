# hhadp::distributed: the coordinator of a distributed run and what it keeps
# (docs/DISTRIBUTED.md).
add_library(hhadp_distributed STATIC
  coordinator.cpp
  lease_book.cpp
  path_schedule.cpp
  table_sync.cpp
  checkpoint.cpp
)
add_library(hhadp::distributed ALIAS hhadp_distributed)
target_link_libraries(hhadp_distributed PUBLIC hhadp::learning hhadp::transport
                      nlohmann_json::nlohmann_json
                      PRIVATE hhadp_flags hdf5::hdf5 OpenSSL::Crypto)
