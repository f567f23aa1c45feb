# hhadp::testing: code only tests and benchmarks use: the odeint reference integrator
# the train models are checked against, and the helpers that run `hhadp` processes.
find_package(Boost 1.74 REQUIRED)  # odeint, header-only
add_library(hhadp_testing STATIC reference.cpp)
add_library(hhadp::testing ALIAS hhadp_testing)
target_link_libraries(hhadp_testing PUBLIC hhadp::common PRIVATE hhadp_flags Boost::headers)
