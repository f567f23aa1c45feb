add_library(hhadp_worker STATIC worker.cpp)
add_library(hhadp::worker ALIAS hhadp_worker)
target_link_libraries(hhadp_worker PUBLIC hhadp::distributed hhadp::learning hhadp::transport PRIVATE hhadp_flags)
