#pragma once
// Progress of long work (training, evaluation, the DP, the coordinator): a live
// single line on a terminal, plain periodic lines in logs, or JSON lines for
// machines. One producer calls Update(); Snapshot() may be read from any thread.
// Also the process-wide log (`--log-level`, `--log-format`, `--quiet`): hhadp::logging
// below. A progress line and a log event share one JSON shape:
//   {"time", "level", "source", "event", "msg"?, ...fields}
//
//   Progress p(ProgressOptions{.total = 1000, .label = "evaluate"});
//   for (long i = 1; i <= 1000; ++i) p.Update(i, objective_kN2);
//   p.Finish();
#include <chrono>
#include <cstdio>
#include <functional>
#include <limits>
#include <memory>
#include <mutex>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "common/enum_names.h"

namespace hhadp {

// How log lines and progress are written: text for people, one JSON object per line
// for machines (`--log-format`).
enum class LogFormat { kText, kJson };
inline constexpr EnumNameTable<LogFormat, 2> kLogFormatNames{
    {{LogFormat::kText, "text"}, {LogFormat::kJson, "json"}}};
constexpr const auto& EnumNames(LogFormat) {
  return kLogFormatNames;
}

enum class ProgressMode {
  kAuto,   // JSON lines with --log-format json; else a live line if the stream is a
           // terminal, plain lines otherwise
  kLive,   // "\r"-rewritten single line
  kPlain,  // one line every plain_interval_s
  kJson,   // one JSON object per line, every plain_interval_s
  kOff,
};

struct ProgressOptions {
  long total = 0;                  // 0: unknown (no percentage, no ETA)
  std::string label = "progress";  // the line's first word; "source" in JSON
  std::string objective_name = "objective";
  std::string objective_unit = "kN^2";
  ProgressMode mode = ProgressMode::kAuto;
  bool quiet = false;               // --quiet: no terminal output (JSON to a file stays)
  std::string log_level = "info";   // --log-level: progress is info; warn/error hide it
  double live_interval_s = 0.2;     // redraw period of the live line
  double plain_interval_s = 10.0;   // period of plain and JSON lines
  int moving_average_window = 100;  // updates averaged for the objective
  std::FILE* stream = stderr;       // terminal/log output
  // JSON lines go here. With mode kJson: instead of the terminal (empty: to `stream`);
  // with any other mode: in addition to it, every plain_interval_s, even when quiet.
  std::string json_path;
  // Seconds since an arbitrary origin; steady clock when empty (tests inject one).
  std::function<double()> clock_s;

  void Validate() const;  // throws InputError naming the bad field
};

// What a progress line shows; also what Snapshot() returns.
struct ProgressSnapshot {
  long done = 0;
  long total = 0;
  double elapsed_s = 0.0;
  double rate_per_s = 0.0;  // over the whole run so far
  double eta_s = std::numeric_limits<double>::quiet_NaN();
  double objective = std::numeric_limits<double>::quiet_NaN();  // last value
  double objective_moving_average = std::numeric_limits<double>::quiet_NaN();
  bool finished = false;
};

// "evaluate  120/300 (40.0%)  85.3 it/s  objective avg 4.73e+04 kN^2  ETA 2 s", then
// the detail text, if any.
std::string FormatProgressLine(const ProgressOptions& options, const ProgressSnapshot& s,
                               const std::string& detail = "");
// {"time":..,"level":"info","source":label,"event":"progress"|"finished","done":..,
//  "total":..,...} with the detail fields merged in (no trailing newline).
std::string FormatProgressJson(const ProgressOptions& options, const ProgressSnapshot& s,
                               const nlohmann::ordered_json& detail = {});
// "1 h 02 min", "3 min 05 s", "12 s"
std::string FormatDuration(double seconds);

class Progress {
 public:
  explicit Progress(ProgressOptions options);
  ~Progress();  // without Finish(): ends a live line, prints nothing more
  Progress(const Progress&) = delete;
  Progress& operator=(const Progress&) = delete;

  // `done` items finished so far; `objective` of the latest item (NaN: none).
  void Update(long done, double objective = std::numeric_limits<double>::quiet_NaN());
  // Starts the objective's moving average afresh (e.g. at the next method of an
  // evaluation, whose trips cost differently); the counts and the rate go on.
  void ResetMovingAverage();
  // What the producer adds to each line from now on: text after the standard fields,
  // and the same figures as JSON fields (e.g. the coordinator's workers and staleness).
  void SetDetail(std::string text, nlohmann::ordered_json fields);
  // Prints the final line (always, unless quiet/off) and stops. Idempotent.
  void Finish();
  ProgressSnapshot Snapshot() const;
  // The mode in use after resolving kAuto, --quiet and --log-level.
  ProgressMode mode() const { return mode_; }

 private:
  double Now() const;
  ProgressSnapshot SnapshotLocked() const;
  void Emit(const ProgressSnapshot& s, bool final_line);

  ProgressOptions opt_;
  ProgressMode mode_;
  double start_s_ = 0.0;
  double last_emit_s_ = -1e300;
  long done_ = 0;
  double objective_ = std::numeric_limits<double>::quiet_NaN();
  std::string detail_text_;
  nlohmann::ordered_json detail_fields_;
  std::vector<double> window_;  // ring buffer of recent objectives
  size_t window_next_ = 0;
  double window_sum_ = 0.0;
  bool finished_ = false;
  size_t live_width_ = 0;              // characters of the last live line (to blank it)
  std::shared_ptr<void> json_logger_;  // spdlog logger, type hidden from includers
  double last_json_s_ = -1e300;        // JSON file next to a terminal mode
  std::shared_ptr<void> json_file_;    // that file's logger (null: none)
  mutable std::mutex mutex_;
};

// The process-wide log on stderr. Text: "hhadp: warning: ..." for the process's own
// messages, "[source] ..." for a named source (a coordinator, a worker); JSON: one
// object per line as above. `hhadp --log-level L --log-format F` and `--quiet` set it
// once in main.
namespace logging {

// level: trace|debug|info|warn|error|off (InputError otherwise). quiet: at least warn.
void Configure(const std::string& level, bool quiet = false, LogFormat format = LogFormat::kText);
LogFormat Format();
bool Enabled(std::string_view level);  // would a line at `level` be written?
bool DebugEnabled();                   // to skip building expensive debug text
// One event from `source` (empty: the process itself).
void Event(std::string_view level, std::string_view source, std::string_view event,
           std::string_view message, const nlohmann::ordered_json& fields = {});
// The JSON object of an event (what Event writes in JSON format).
nlohmann::ordered_json EventJson(std::string_view level, std::string_view source,
                                 std::string_view event, std::string_view message,
                                 const nlohmann::ordered_json& fields = {});
void Debug(std::string_view message);
void Info(std::string_view message);
void Warn(std::string_view message);
void Error(std::string_view message);

}  // namespace logging

}  // namespace hhadp
