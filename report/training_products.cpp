#include "report/training_products.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <memory>
#include <ostream>

#include <fmt/format.h>

#include "common/error.h"
#include "common/simulator.h"
#include "common/version.h"
#include "report/plots.h"
#include "trainer/learning/table_io.h"

namespace hhadp {
namespace {

namespace fs = std::filesystem;

std::ofstream OpenOut(const fs::path& path) {
  std::ofstream out(path);
  if (!out) throw InputError(fmt::format("{}: cannot write", path.string()));
  return out;
}

void WritePolicyCsv(const fs::path& path, const LearningProblem& problem, const GreedyRun& run,
                    int trips) {
  const Scenario& sc = problem.scenario();
  std::ofstream pc = OpenOut(path);
  const auto& axes = problem.aggregation().axes();
  pc << "# greedy policy over pre-decision cells met in " << trips << " greedy trips\n";
  pc << "cell,decisions";
  for (const auto& a : axes) pc << "," << a.name() << "_" << a.unit();
  for (int gi = 1; gi <= sc.train.groups(); ++gi) pc << ",notch_kPa_g" << gi;
  const auto& levels = problem.aggregation().dynamic_brake_levels();
  if (!levels.empty()) pc << ",dynamic_brake_level";  // fraction of F_max (the choice)
  pc << "\n";
  std::vector<std::vector<double>> edges;
  for (const auto& a : axes) edges.push_back(a.edges_export(sc));
  for (const auto& [cell, actions] : run.decisions) {
    int best = 0;
    long best_n = -1, total = 0;
    for (const auto& [code, n] : actions) {
      total += n;
      if (n > best_n) {
        best_n = n;
        best = code;
      }
    }
    pc << cell << "," << total;
    const auto bins = problem.aggregation().Decompose(cell);
    for (size_t i = 0; i < axes.size(); ++i) pc << "," << edges[i][bins[i]];
    const NotchAction a = problem.ActionOfCode(best);
    for (int gi = 0; gi < sc.train.groups(); ++gi)
      pc << "," << sc.brake.notches_kPa[a.notch[static_cast<size_t>(gi)]];
    if (!levels.empty()) pc << "," << levels[a.dynamic_brake_option];
    pc << "\n";
  }
}

// summary.json's "training" object: the table, the objective curve's ends and the
// caller's figures (`extra`).
nlohmann::json TrainingFigures(const LearningProblem& problem, const ValueTable& table,
                               const LearnerOptions& learner,
                               const std::vector<double>& objective_N2, int window,
                               const nlohmann::json& extra) {
  nlohmann::json training = {{"cells_touched", table.touched()},
                             {"table_cells", table.cells()},
                             {"table_bytes", table.bytes()},
                             {"bytes_per_entry", table.bytes_per_entry()},
                             {"storage", table.dense() ? "dense" : "hash"},
                             {"table_version", table.version()},
                             {"initial_value_kN2", InitialValue(problem, table, learner) * 1e-6}};
  if (!objective_N2.empty()) {
    training["first_objective_kN2"] = objective_N2.front() * 1e-6;
    training["final_objective_kN2"] = objective_N2.back() * 1e-6;
    const size_t w = std::min(objective_N2.size(), static_cast<size_t>(std::max(1, window)));
    double tail = 0.0;
    for (size_t i = objective_N2.size() - w; i < objective_N2.size(); ++i) tail += objective_N2[i];
    training["final_moving_average_kN2"] = tail / static_cast<double>(w) * 1e-6;
  }
  if (extra.is_object())
    for (const auto& [k, v] : extra.items()) training[k] = v;
  return training;
}

// summary.json but its "training" object.
nlohmann::json Summary(const Scenario& sc, const TrainConfig& cfg, const LearningProblem& problem,
                       const GreedyCheck& check, std::uint64_t iterations,
                       const ProductOptions& opt) {
  nlohmann::json j;
  j["hhadp_version"] = kVersion;
  // The trip time and the notches too: `hhadp report` states arrival and notch shares
  // against them without the scenario file.
  j["scenario"] = {{"name", sc.name},
                   {"hash", sc.hash},
                   {"path", opt.scenario_path},
                   {"trip_time_s", sc.trip.trip_time_s},
                   {"notches_kPa", sc.brake.notches_kPa}};
  j["aggregation"] = problem.aggregation().Describe(sc);
  j["config"] = FieldsToJson(cfg);
  j["algorithm"] = ToString(cfg.learner.algorithm);
  j["iterations"] = iterations;
  j["greedy"] = FieldsToJson(check);
  // The exported table is the final one: the convergence test says whether it settled.
  j["exported_table"] = {{"source", "final"}, {"paths", iterations}};
  if (opt.convergence != nullptr) {
    j["convergence"] = FieldsToJson(opt.convergence->Report());
    j["convergence"]["criterion"] = FieldsToJson(cfg.convergence);
  }
  return j;
}

// The trajectory, couplers and convergence plots; a plot that cannot be drawn warns.
void DrawTrainingPlots(const fs::path& dir, const Scenario& sc, Algorithm alg,
                       const ProductOptions& opt, bool have_checks) {
  report::PlotOptions po;
  po.out_dir = dir.string();
  po.scenario_name = sc.name;
  auto attempt = [&](report::PlotKind kind, const fs::path& csv, const std::string& stem,
                     const std::string& title, const std::vector<std::string>& labels) {
    po.stem = stem;
    po.title = title;
    try {
      report::MakePlot(kind, {csv.string()}, &sc, po, labels);
    } catch (const std::exception& e) {
      if (opt.log != nullptr)
        *opt.log << fmt::format("hhadp: warning: {}.png not drawn: {}\n", stem, e.what());
    }
  };
  const std::string label = alg == Algorithm::kAdp ? "ADP" : "Q-learning";
  attempt(report::PlotKind::kTrajectory, dir / "greedy_trajectory.csv", "trajectory",
          fmt::format("{} — greedy {} policy: speed, grade and notches", sc.name, label), {});
  attempt(report::PlotKind::kCouplers, dir / "greedy_trajectory.csv", "couplers",
          fmt::format("{} — greedy {} policy: coupler forces", sc.name, label), {});
  po.log_y = true;
  if (have_checks) {
    po.greedy_checks_csv = (dir / "greedy_checks.csv").string();
    po.converged_at_iteration = static_cast<double>(opt.convergence->converged_at_path());
  }
  attempt(report::PlotKind::kConvergence, dir / "convergence.csv", "convergence",
          fmt::format("{} — {} objective per iteration", sc.name, label), {label});
}

// The one-line results: greedy trips, notch shares, a warning for a rule-breaking
// policy, the convergence verdict and the files written.
void LogResults(std::ostream& log, const std::string& out_dir, const Scenario& sc,
                const GreedyCheck& check, const ProductOptions& opt, bool have_checks) {
  std::string shares;
  for (size_t k = 0; k < check.notch_share.size(); ++k)
    shares += fmt::format("{}{} kPa {:.1f}%", k ? ", " : "", sc.brake.notches_kPa[k],
                          100.0 * check.notch_share[k]);
  log << fmt::format(
      "greedy trips           {}: objective mean {:.6g} / max {:.6g} / min {:.6g} kN^2, rule "
      "violations {}, speed-violation epochs {}, latest arrival {:.1f} s, fallbacks {}\n",
      check.trips, check.objective_mean_N2 * 1e-6, check.objective_max_N2 * 1e-6,
      check.objective_min_N2 * 1e-6, check.rule_violations, check.speed_violation_epochs,
      check.latest_arrival_s, check.fallbacks);
  log << fmt::format("greedy notch shares    {}\n", shares);
  if (check.rule_violations > 0 || check.speed_violation_epochs > 0)
    log << fmt::format(
        "hhadp: warning: the greedy policy of this table breaks {} rule(s) (latest arrival "
        "{:.1f} s); train longer (--iterations, --until-converged) and check it with "
        "hhadp drive before using it\n",
        check.rule_violations, check.latest_arrival_s);
  if (opt.convergence != nullptr) {
    const ConvergenceReport cr = opt.convergence->Report();
    log << fmt::format(
        "convergence            {} ({} tests every {} paths, {} greedy trips each{})\n",
        cr.converged ? fmt::format("converged: yes, at path {}", cr.converged_at_path)
                     : std::string("converged: no"),
        cr.checks, cr.every_paths, cr.trips, cr.stopped_when_converged ? "; stopped there" : "");
  }
  log << fmt::format(
      "wrote                  {}/{{value_table.h5,policy.csv,convergence.csv,summary.json,"
      "greedy_trajectory.csv,train.toml{}{}}}\n",
      out_dir, have_checks ? ",greedy_checks.csv" : "",
      opt.plots ? ",trajectory.png,couplers.png,convergence.png" : "");
}

}  // namespace

void WriteConvergenceCsv(const std::string& path, const std::vector<double>& objective_N2,
                         int window) {
  std::ofstream cc = OpenOut(path);
  const auto w = static_cast<size_t>(std::max(1, window));
  cc << "iteration,objective_kN2,moving_average_kN2\n";
  double sum = 0.0;
  for (size_t i = 0; i < objective_N2.size(); ++i) {
    sum += objective_N2[i];
    if (i >= w) sum -= objective_N2[i - w];
    const double avg = sum / static_cast<double>(std::min(w, i + 1));
    cc << fmt::format("{},{:.8g},{:.8g}\n", i + 1, objective_N2[i] * 1e-6, avg * 1e-6);
  }
  if (!cc) throw InputError(fmt::format("{}: write failed", path));
}

void WriteTrainingProducts(const std::string& out_dir, const Scenario& sc, const TrainConfig& cfg,
                           const LearningProblem& problem, const ValueTable& table,
                           const GreedyRun& greedy, const std::vector<double>& objective_N2,
                           const nlohmann::json& summary_extra, const ProductOptions& opt) {
  const Algorithm alg = cfg.learner.algorithm;
  HHADP_CHECK(table.cells() == TableCells(problem, alg), "table sized for the problem");
  HHADP_CHECK(sc.hash == problem.scenario().hash, "products of the problem's scenario");
  HHADP_CHECK(greedy.check.trips > 0 && !greedy.first.records.empty(),
              "greedy trips with the first trip's records");
  const fs::path dir(out_dir);
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) throw InputError(fmt::format("{}: cannot create: {}", out_dir, ec.message()));
  const std::uint64_t iterations =
      opt.iterations > 0 ? opt.iterations : static_cast<std::uint64_t>(objective_N2.size());
  fs::remove(dir / "value_table_final.h5", ec);  // an earlier run's policy selection
  const int window =
      opt.moving_average_window > 0 ? opt.moving_average_window : cfg.learner.moving_average_window;

  // Table, convergence curve, training file, the greedy trips.
  const TableFile file = MakeTableFile(problem, alg, table, iterations);
  WriteTableFile((dir / "value_table.h5").string(), file);
  if (opt.csv) WriteTableFile((dir / "value_table.csv").string(), file);
  WriteConvergenceCsv((dir / "convergence.csv").string(), objective_N2, window);
  OpenOut(dir / "train.toml") << TrainConfigToToml(cfg);
  WriteTrajectoryCsv((dir / "greedy_trajectory.csv").string(), greedy.first, sc);
  WritePolicyCsv(dir / "policy.csv", problem, greedy, greedy.check.trips);

  nlohmann::json j = Summary(sc, cfg, problem, greedy.check, iterations, opt);
  j["training"] = TrainingFigures(problem, table, cfg.learner, objective_N2, window, summary_extra);
  const bool have_checks = opt.convergence != nullptr && !opt.convergence->checks().empty();
  if (have_checks)
    WriteGreedyChecksCsv((dir / "greedy_checks.csv").string(), opt.convergence->checks());
  else
    fs::remove(dir / "greedy_checks.csv", ec);
  OpenOut(dir / "summary.json") << j.dump(2) << "\n";

  if (opt.plots) DrawTrainingPlots(dir, sc, alg, opt, have_checks);
  if (opt.log != nullptr) LogResults(*opt.log, out_dir, sc, greedy.check, opt, have_checks);
}

}  // namespace hhadp
