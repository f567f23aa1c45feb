# hhadp::report: gnuplot-driven plots and HTML/Markdown reports of runs.
add_library(hhadp_report STATIC
  csv_table.cpp
  gnuplot.cpp
  plots.cpp
  html_report.cpp
)
add_library(hhadp::report ALIAS hhadp_report)
target_link_libraries(hhadp_report
  PUBLIC hhadp::common
  PRIVATE hhadp_flags fmt::fmt nlohmann_json::nlohmann_json)
