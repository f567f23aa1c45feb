// `hhadp export`: converts a value table between HDF5 and CSV (by extension), or
// prints its description; with --scenario it also checks the table against it.
#include <iostream>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "app/cli.h"
#include "common/error.h"
#include "common/scenario.h"
#include "trainer/learning/table_io.h"
#include "trainer/learning/train_config.h"

namespace hhadp::cli {
namespace {

// "hdf5" or "csv" by extension, as ReadTableFile/WriteTableFile decide.
std::string TableFormat(const std::string& path) {
  auto ends = [&](const std::string& ext) {
    return path.size() >= ext.size() &&
           path.compare(path.size() - ext.size(), ext.size(), ext) == 0;
  };
  if (ends(".h5") || ends(".hdf5")) return "hdf5";
  if (ends(".csv")) return "csv";
  throw InputError(fmt::format("{}: unknown table format (use .h5, .hdf5 or .csv)", path));
}

struct ExportOptions {
  std::string table, out, scenario, config;
  bool describe = false;
};

CLI::App* AddExportCommand(CLI::App& app, GlobalOptions& g, ExportOptions& o) {
  CLI::App* sub =
      app.add_subcommand("export", "Convert a value table (HDF5 <-> CSV) or describe it");
  sub->footer(
      "Examples:\n"
      "  hhadp export --table runs/case1/value_table.h5 --out case1_values.csv\n"
      "  hhadp export --table runs/case1/value_table.h5 --describe\n"
      "  hhadp export --table t.h5 --scenario scenarios/case1.toml --config runs/case1/train.toml "
      "--out t.csv");
  sub->add_option("--table", o.table, "Value table (.h5/.hdf5 or .csv)")
      ->required()
      ->check(CLI::ExistingFile);
  sub->add_option("--out", o.out, "Output table (.h5/.hdf5 or .csv)");
  sub->add_option("--scenario", o.scenario, "Check the table against this scenario")
      ->check(CLI::ExistingFile);
  sub->add_option("--config", o.config, "Training file of the table (with --scenario)")
      ->check(CLI::ExistingFile);
  sub->add_flag("--describe", o.describe, "Print the table's metadata and axes as JSON");
  AddDryRunFlag(sub, g, "what it would convert (table read and checked, nothing written) as JSON");
  return sub;
}

void PrintExportDryRun(const ExportOptions& o, const TableFile& f) {
  nlohmann::ordered_json j;
  j["command"] = "export";
  j["table"] = {{"path", o.table},
                {"format", TableFormat(o.table)},
                {"algorithm", f.meta.algorithm},
                {"scenario_name", f.meta.scenario_name},
                {"scenario_hash", f.meta.scenario_hash},
                {"cells", f.meta.cells},
                {"entries", f.entries.size()}};
  j["checked_against"] =
      o.scenario.empty() ? nlohmann::ordered_json(nullptr)
                         : nlohmann::ordered_json{
                               {"scenario", o.scenario},
                               {"config", o.config.empty() ? nlohmann::ordered_json("(defaults)")
                                                           : nlohmann::ordered_json(o.config)}};
  j["describe"] = o.describe;
  j["out"] = o.out.empty()
                 ? nlohmann::ordered_json(nullptr)
                 : nlohmann::ordered_json{{"path", o.out}, {"format", TableFormat(o.out)}};
  std::cout << j.dump(2) << "\n";
}

void PrintDescription(const TableFile& f) {
  nlohmann::json j;
  j["format"] = f.meta.format;
  j["format_version"] = f.meta.format_version;
  j["hhadp_version"] = f.meta.hhadp_version;
  j["scenario_name"] = f.meta.scenario_name;
  j["scenario_hash"] = f.meta.scenario_hash;
  j["algorithm"] = f.meta.algorithm;
  j["cells"] = f.meta.cells;
  j["action_count"] = f.meta.action_count;
  j["table_version"] = f.meta.table_version;
  j["iterations"] = f.meta.iterations;
  j["entries"] = f.entries.size();
  j["aggregation"] = nlohmann::json::parse(f.meta.aggregation_json);
  std::cout << j.dump(2) << "\n";
}

int RunExport(const ExportOptions& o, const GlobalOptions& g) {
  if (o.out.empty() && !o.describe) throw InputError("export: give --out FILE or --describe");
  if (!o.out.empty()) TableFormat(o.out);  // a bad extension fails before the read
  const TableFile f = ReadTableFile(o.table);
  if (!o.scenario.empty()) {
    const Scenario sc = LoadScenario(o.scenario);
    const TrainConfig cfg =
        o.config.empty() ? DefaultTrainConfig(sc) : LoadTrainConfig(o.config, sc);
    LearningProblem problem(sc, cfg.aggregation, cfg.lookahead, cfg.controller);
    CheckTableMatches(f, problem,
                      f.meta.algorithm == "adp" ? Algorithm::kAdp : Algorithm::kQLearning, o.table);
  }
  if (g.dry_run) {
    PrintExportDryRun(o, f);
    return kExitOk;
  }
  if (o.describe) PrintDescription(f);
  if (!o.out.empty()) {
    WriteTableFile(o.out, f);
    if (!g.quiet)
      std::cout << fmt::format("wrote {} ({} entries, {} cells, scenario {})\n", o.out,
                               f.entries.size(), f.meta.cells, f.meta.scenario_name);
  }
  return kExitOk;
}

}  // namespace

RunFn SetupExport(CLI::App& app, GlobalOptions& g) {
  auto o = std::make_shared<ExportOptions>();
  AddExportCommand(app, g, *o);
  return [o, &g]() -> int { return RunExport(*o, g); };
}

}  // namespace hhadp::cli
