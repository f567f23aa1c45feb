#include "common/progress.h"

#include <unistd.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <ctime>
#include <iterator>
#include <optional>

#include <fmt/format.h>
#include <spdlog/logger.h>
#include <spdlog/sinks/basic_file_sink.h>
#include <spdlog/sinks/stdout_sinks.h>
#include <spdlog/spdlog.h>

#include "common/error.h"

namespace hhadp {
namespace {

bool LevelHidesInfo(const std::string& level) {
  return level == "warn" || level == "error" || level == "critical" || level == "off";
}

nlohmann::ordered_json Number(double v) {
  return std::isfinite(v) ? nlohmann::ordered_json(v) : nlohmann::ordered_json(nullptr);
}

std::string Dump(const nlohmann::ordered_json& j) {
  return j.dump(-1, ' ', false, nlohmann::ordered_json::error_handler_t::replace);
}

ProgressMode ResolveMode(const ProgressOptions& o) {
  const bool silent = o.quiet || LevelHidesInfo(o.log_level);
  const bool json = o.mode == ProgressMode::kJson ||
                    (o.mode == ProgressMode::kAuto && logging::Format() == LogFormat::kJson);
  if (json) return (silent && o.json_path.empty()) ? ProgressMode::kOff : ProgressMode::kJson;
  if (silent || o.mode == ProgressMode::kOff || o.stream == nullptr) return ProgressMode::kOff;
  if (o.mode != ProgressMode::kAuto) return o.mode;
  return isatty(fileno(o.stream)) ? ProgressMode::kLive : ProgressMode::kPlain;
}

std::shared_ptr<spdlog::logger> MakeJsonLogger(const ProgressOptions& o) {
  spdlog::sink_ptr sink;
  if (!o.json_path.empty()) {
    try {
      sink = std::make_shared<spdlog::sinks::basic_file_sink_mt>(o.json_path, false);
    } catch (const spdlog::spdlog_ex& e) {
      throw InputError(fmt::format("{}: cannot open progress log: {}", o.json_path, e.what()));
    }
  } else {
    sink = std::make_shared<spdlog::sinks::stderr_sink_mt>();
  }
  auto logger = std::make_shared<spdlog::logger>("progress." + o.label, std::move(sink));
  logger->set_pattern("%v");
  logger->set_level(spdlog::level::info);
  logger->flush_on(spdlog::level::info);
  return logger;
}

}  // namespace

void ProgressOptions::Validate() const {
  if (total < 0) throw InputError(fmt::format("progress: total = {}: must be >= 0", total));
  if (!(live_interval_s >= 0.0))
    throw InputError(fmt::format("progress: live_interval_s = {}: must be >= 0", live_interval_s));
  if (!(plain_interval_s >= 0.0))
    throw InputError(
        fmt::format("progress: plain_interval_s = {}: must be >= 0", plain_interval_s));
  if (moving_average_window < 1)
    throw InputError(
        fmt::format("progress: moving_average_window = {}: must be >= 1", moving_average_window));
}

std::string FormatDuration(double seconds) {
  if (!std::isfinite(seconds)) return "?";
  const long s = std::lround(std::max(0.0, seconds));
  if (s >= 3600) return fmt::format("{} h {:02d} min", s / 3600, (s % 3600) / 60);
  if (s >= 60) return fmt::format("{} min {:02d} s", s / 60, s % 60);
  return fmt::format("{} s", s);
}

std::string FormatProgressLine(const ProgressOptions& o, const ProgressSnapshot& s,
                               const std::string& detail) {
  std::string line = o.label + "  ";
  if (s.total > 0)
    line += fmt::format("{}/{} ({:.1f}%)", s.done, s.total,
                        100.0 * static_cast<double>(s.done) / static_cast<double>(s.total));
  else
    line += fmt::format("{}", s.done);
  line += fmt::format("  {:.3g} it/s", s.rate_per_s);
  if (std::isfinite(s.objective_moving_average))
    line += fmt::format("  {} avg {:.4g} {}", o.objective_name, s.objective_moving_average,
                        o.objective_unit);
  if (!detail.empty()) line += "  " + detail;
  if (s.finished)
    line += fmt::format("  done in {}", FormatDuration(s.elapsed_s));
  else if (std::isfinite(s.eta_s))
    line += fmt::format("  ETA {}", FormatDuration(s.eta_s));
  return line;
}

std::string FormatProgressJson(const ProgressOptions& o, const ProgressSnapshot& s,
                               const nlohmann::ordered_json& detail) {
  nlohmann::ordered_json f = {{"done", s.done},
                              {"total", s.total},
                              {"elapsed_s", Number(s.elapsed_s)},
                              {"rate_per_s", Number(s.rate_per_s)},
                              {"eta_s", Number(s.eta_s)},
                              {"objective", Number(s.objective)},
                              {"objective_moving_average", Number(s.objective_moving_average)},
                              {"objective_unit", o.objective_unit}};
  if (detail.is_object())
    for (const auto& [k, v] : detail.items()) f[k] = v;
  return Dump(logging::EventJson("info", o.label, s.finished ? "finished" : "progress", "", f));
}

Progress::Progress(ProgressOptions options) : opt_(std::move(options)) {
  opt_.Validate();
  mode_ = ResolveMode(opt_);
  if (mode_ == ProgressMode::kJson) json_logger_ = MakeJsonLogger(opt_);
  if (mode_ != ProgressMode::kJson && !opt_.json_path.empty()) json_file_ = MakeJsonLogger(opt_);
  window_.reserve(static_cast<size_t>(opt_.moving_average_window));
  start_s_ = Now();
}

// Abandoned (an exception unwound past it): end a live line, print no summary.
Progress::~Progress() {
  std::lock_guard lock(mutex_);
  if (!finished_ && mode_ == ProgressMode::kLive && live_width_ > 0) std::fputc('\n', opt_.stream);
}

double Progress::Now() const {
  if (opt_.clock_s) return opt_.clock_s();
  using Clock = std::chrono::steady_clock;
  return std::chrono::duration<double>(Clock::now().time_since_epoch()).count();
}

void Progress::Update(long done, double objective) {
  std::lock_guard lock(mutex_);
  if (finished_) return;
  done_ = std::max(done_, done);
  if (std::isfinite(objective)) {
    objective_ = objective;
    if (window_.size() < static_cast<size_t>(opt_.moving_average_window)) {
      window_.push_back(objective);
    } else {
      window_sum_ -= window_[window_next_];
      window_[window_next_] = objective;
      window_next_ = (window_next_ + 1) % window_.size();
    }
    window_sum_ += objective;
    if (window_next_ == 0 && window_.size() == static_cast<size_t>(opt_.moving_average_window)) {
      window_sum_ = 0.0;  // re-sum once per lap so rounding does not drift
      for (double v : window_) window_sum_ += v;
    }
  }
  const double now = Now();
  if (json_file_ && now - last_json_s_ >= opt_.plain_interval_s) {
    last_json_s_ = now;
    static_cast<spdlog::logger*>(json_file_.get())
        ->info(FormatProgressJson(opt_, SnapshotLocked(), detail_fields_));
  }
  const double interval =
      mode_ == ProgressMode::kLive ? opt_.live_interval_s : opt_.plain_interval_s;
  if (mode_ == ProgressMode::kOff || now - last_emit_s_ < interval) return;
  last_emit_s_ = now;
  Emit(SnapshotLocked(), false);
}

void Progress::ResetMovingAverage() {
  std::lock_guard lock(mutex_);
  window_.clear();
  window_next_ = 0;
  window_sum_ = 0.0;
}

void Progress::SetDetail(std::string text, nlohmann::ordered_json fields) {
  std::lock_guard lock(mutex_);
  detail_text_ = std::move(text);
  detail_fields_ = std::move(fields);
}

void Progress::Finish() {
  std::lock_guard lock(mutex_);
  if (finished_) return;
  finished_ = true;
  if (json_file_)
    static_cast<spdlog::logger*>(json_file_.get())
        ->info(FormatProgressJson(opt_, SnapshotLocked(), detail_fields_));
  if (mode_ != ProgressMode::kOff) Emit(SnapshotLocked(), true);
}

ProgressSnapshot Progress::Snapshot() const {
  std::lock_guard lock(mutex_);
  return SnapshotLocked();
}

ProgressSnapshot Progress::SnapshotLocked() const {
  ProgressSnapshot s;
  s.done = done_;
  s.total = opt_.total;
  s.elapsed_s = std::max(0.0, Now() - start_s_);
  s.rate_per_s = s.elapsed_s > 0.0 ? static_cast<double>(done_) / s.elapsed_s : 0.0;
  if (opt_.total > 0 && s.rate_per_s > 0.0)
    s.eta_s = static_cast<double>(std::max(0L, opt_.total - done_)) / s.rate_per_s;
  s.objective = objective_;
  if (!window_.empty())
    s.objective_moving_average = window_sum_ / static_cast<double>(window_.size());
  s.finished = finished_;
  return s;
}

void Progress::Emit(const ProgressSnapshot& s, bool final_line) {
  if (mode_ == ProgressMode::kJson) {
    static_cast<spdlog::logger*>(json_logger_.get())
        ->info(FormatProgressJson(opt_, s, detail_fields_));
    return;
  }
  const std::string line = FormatProgressLine(opt_, s, detail_text_);
  if (mode_ == ProgressMode::kLive) {
    const size_t pad = live_width_ > line.size() ? live_width_ - line.size() : 0;
    std::fprintf(opt_.stream, "\r%s%*s", line.c_str(), static_cast<int>(pad), "");
    live_width_ = line.size();
    if (final_line) std::fputc('\n', opt_.stream);
  } else {
    std::fprintf(opt_.stream, "%s\n", line.c_str());
  }
  std::fflush(opt_.stream);
}

namespace logging {
namespace {

struct LogState {
  std::mutex mutex;
  LogFormat format = LogFormat::kText;
};

LogState& State() {
  static LogState state;
  return state;
}

// Every line as given ("%v"): the text and JSON shapes are made here, not by spdlog.
std::shared_ptr<spdlog::logger> Logger() {
  static const std::shared_ptr<spdlog::logger> logger = [] {
    auto l = std::make_shared<spdlog::logger>("hhadp",
                                              std::make_shared<spdlog::sinks::stderr_sink_mt>());
    l->set_pattern("%v");
    l->set_level(spdlog::level::info);
    l->flush_on(spdlog::level::trace);
    spdlog::set_default_logger(l);
    return l;
  }();
  return logger;
}

constexpr std::array<std::pair<std::string_view, spdlog::level::level_enum>, 7> kLevels{
    {{"trace", spdlog::level::trace},
     {"debug", spdlog::level::debug},
     {"info", spdlog::level::info},
     {"warn", spdlog::level::warn},
     {"warning", spdlog::level::warn},
     {"error", spdlog::level::err},
     {"off", spdlog::level::off}}};

std::optional<spdlog::level::level_enum> LevelNamed(std::string_view name) {
  for (const auto& [n, l] : kLevels)
    if (n == name) return l;
  return std::nullopt;
}

std::string UtcNowIso() {
  using namespace std::chrono;
  const auto now = system_clock::now();
  const std::time_t t = system_clock::to_time_t(now);
  std::tm tm{};
  gmtime_r(&t, &tm);
  const long ms =
      static_cast<long>(duration_cast<milliseconds>(now.time_since_epoch()).count() % 1000);
  char buf[40];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%S", &tm);
  return fmt::format("{}.{:03d}Z", buf, ms);
}

}  // namespace

void Configure(const std::string& level, bool quiet, LogFormat format) {
  const auto l = LevelNamed(level);
  if (!l || level == "warning")
    throw InputError(
        fmt::format("--log-level {}: must be trace, debug, info, warn, error or off", level));
  const spdlog::level::level_enum effective =
      quiet && *l < spdlog::level::warn ? spdlog::level::warn : *l;
  Logger()->set_level(effective);
  spdlog::set_level(effective);
  std::lock_guard lock(State().mutex);
  State().format = format;
}

LogFormat Format() {
  std::lock_guard lock(State().mutex);
  return State().format;
}

bool Enabled(std::string_view level) {
  const auto l = LevelNamed(level);
  return l && Logger()->should_log(*l);
}

bool DebugEnabled() {
  return Logger()->should_log(spdlog::level::debug);
}

nlohmann::ordered_json EventJson(std::string_view level, std::string_view source,
                                 std::string_view event, std::string_view message,
                                 const nlohmann::ordered_json& fields) {
  nlohmann::ordered_json j = {{"time", UtcNowIso()},
                              {"level", level},
                              {"source", source.empty() ? std::string_view("hhadp") : source},
                              {"event", event.empty() ? std::string_view("log") : event}};
  if (!message.empty()) j["msg"] = message;
  if (fields.is_object())
    for (const auto& [k, v] : fields.items()) j[k] = v;
  return j;
}

void Event(std::string_view level, std::string_view source, std::string_view event,
           std::string_view message, const nlohmann::ordered_json& fields) {
  const auto l = LevelNamed(level);
  if (!l || !Logger()->should_log(*l)) return;
  std::string line;
  if (Format() == LogFormat::kJson) {
    line = Dump(EventJson(level, source, event, message, fields));
  } else if (source.empty()) {
    line = fmt::format("hhadp: {}: {}", level == "warn" ? "warning" : level, message);
  } else {
    line = fmt::format("[{}] {}", source, message);
  }
  Logger()->log(*l, "{}", line);
}

void Debug(std::string_view message) {
  Event("debug", "", "", message);
}
void Info(std::string_view message) {
  Event("info", "", "", message);
}
void Warn(std::string_view message) {
  Event("warn", "", "", message);
}
void Error(std::string_view message) {
  Event("error", "", "", message);
}

}  // namespace logging

}  // namespace hhadp
