// `hhadp steep`: Definition 1 per track section.
#include <iostream>

#include <fmt/format.h>

#include "app/cli.h"
#include "common/scenario.h"
#include "common/steep.h"
#include "common/units.h"

namespace hhadp::cli {

RunFn SetupSteep(CLI::App& app, GlobalOptions& g) {
  auto path = std::make_shared<std::string>();
  CLI::App* sub = app.add_subcommand(
      "steep", "Report which track sections are steep downhills for this train (Definition 1)");
  sub->footer(
      "Prints one row per track section: grade, speed limit, curve radius, the train's\n"
      "acceleration with the brakes released, and whether it is a steep downhill.\n"
      "Example: hhadp steep --scenario scenarios/case2.toml");
  sub->add_option("--scenario", *path, "Scenario TOML file")->required()->check(CLI::ExistingFile);
  AddDryRunFlag(sub, g, "the resolved scenario (TOML, defaults included)");
  return [path, &g]() -> int {
    const Scenario sc = LoadScenario(*path);
    if (g.dry_run) {
      std::cout << ScenarioToToml(sc);
      return kExitOk;
    }
    std::cout << fmt::format("{:>10s} {:>10s} {:>10s} {:>10s} {:>11s} {:>14s}  {}\n", "from_m",
                             "to_m", "grade_pm", "limit_kmh", "radius_m", "accel_mps2", "steep");
    for (const auto& s : SteepSections(sc))
      std::cout << fmt::format("{:10.0f} {:10.0f} {:10.2f} {:10.1f} {:11.0f} {:+14.4f}  {}\n",
                               s.from_m, s.to_m, s.grade_permille, mps_to_kmh(s.speed_limit_mps),
                               s.curve_radius_m, s.acceleration_mps2, s.steep ? "yes" : "no");
    return kExitOk;
  };
}

}  // namespace hhadp::cli
