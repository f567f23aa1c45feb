# hhadp::report: the products of a training run, gnuplot-driven plots and HTML/Markdown
# reports of runs. Above the trainer: it writes what the trainer computed.
add_library(hhadp_report STATIC
  csv_table.cpp
  gnuplot.cpp
  plots.cpp
  html_report.cpp
  training_products.cpp
)
add_library(hhadp::report ALIAS hhadp_report)
target_link_libraries(hhadp_report
  PUBLIC hhadp::policies hhadp::learning hhadp::common
  PRIVATE hhadp_flags fmt::fmt nlohmann_json::nlohmann_json)
