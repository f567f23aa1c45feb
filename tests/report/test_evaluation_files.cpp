#include <filesystem>

#include <gtest/gtest.h>

#include "report/csv_table.h"
#include "trainer/policies/evaluation.h"
#include "trainer/policies/registry.h"

namespace hhadp {
namespace {

Scenario Case(const char* name) {
  return LoadScenario(std::string(HHADP_SOURCE_DIR) + "/scenarios/" + name);
}

// evaluation.csv and runs.csv as the report reads them.
TEST(Evaluation, WritesTablesAndMarkdown) {
  const Scenario sc = Case("case1.toml");
  EvaluationOptions o;
  o.runs = 2;
  const EvaluationResult r = Evaluate(sc, {"lcs", "ics"}, StandardPolicies(), o);
  const auto dir = std::filesystem::temp_directory_path() / "hhadp_eval_unit";
  std::filesystem::create_directories(dir);
  WriteEvaluationCsv((dir / "evaluation.csv").string(), r);
  WriteRunsCsv((dir / "runs.csv").string(), r);
  const auto eval = report::ReadCsv((dir / "evaluation.csv").string());
  const auto runs = report::ReadCsv((dir / "runs.csv").string());
  EXPECT_EQ(eval.rows(), 2u);
  EXPECT_EQ(runs.rows(), 4u);
  EXPECT_EQ(eval.Strings("method"), (std::vector<std::string>{"lcs", "ics"}));
  EXPECT_NEAR(eval.Numbers("mean_objective_kN2")[0], r.methods[0].mean_objective_N2 * 1e-6,
              1e-5 * r.methods[0].mean_objective_N2 * 1e-6);
  EXPECT_EQ(runs.Numbers("path_id")[1], static_cast<double>(kEvaluationPathBase + 1));
  const std::string md = FormatEvaluationMarkdown(r);
  EXPECT_NE(md.find("| lcs |"), std::string::npos);
  EXPECT_NE(md.find("| ics |"), std::string::npos);
  EXPECT_NE(md.find("mean objective (kN²)"), std::string::npos);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace hhadp
