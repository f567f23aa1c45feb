#include "app/local_workers.h"

#include <unistd.h>

#include <atomic>
#include <chrono>
#include <filesystem>
#include <mutex>
#include <sstream>
#include <thread>
#include <vector>

#include <fmt/format.h>

#include "common/child_process.h"
#include "common/progress.h"
#include "worker/worker.h"

namespace hhadp::cli {
namespace {

// The last non-empty line of a log (a dead worker's last error).
std::string LastLine(const std::string& text) {
  std::istringstream in(text);
  std::string line, last;
  while (std::getline(in, line))
    if (!line.empty()) last = line;
  return last;
}

// The worker processes of `train --workers N`: started, watched every 100 ms, and
// restarted (with a new worker id) when one dies, up to `restarts` times in all. When
// none is left and no restart remains, the coordinator is stopped and the run fails
// with the last worker's last error.
class LocalWorkers final : public LocalPool {
 public:
  LocalWorkers(const TrainingRequest& r, Coordinator& coordinator)
      : r_(r), coordinator_(coordinator), restarts_left_(r.worker_restarts) {
    logs_ = r.products.out.empty() ? std::filesystem::temp_directory_path().string()
                                   : r.products.out + "/logs";
    std::filesystem::create_directories(logs_);
    for (int i = 0; i < r.workers; ++i) {
      slots_.emplace_back();
      Start(static_cast<std::size_t>(i));
    }
    thread_ = std::thread([this] { Watch(); });
  }
  ~LocalWorkers() override { Finish(); }

  // No more restarts; the workers stop on the coordinator's stop message, or are ended
  // after 10 s.
  void Finish() override {
    done_.store(true);
    if (thread_.joinable()) thread_.join();
    for (auto& s : slots_)
      if (s.proc) s.proc->WaitOrKill(std::chrono::seconds(10));
  }
  bool failed() const override { return failed_.load(); }
  std::string last_error() override {
    std::lock_guard lock(mutex_);
    return last_error_;
  }
  int restarts() const override { return r_.worker_restarts - restarts_left_; }

 private:
  struct Slot {
    std::unique_ptr<ChildProcess> proc;
    std::string id, log;
    int incarnation = 0;
  };

  void Start(std::size_t i) {
    Slot& s = slots_[i];
    s.id = s.incarnation == 0 ? fmt::format("local-{}-w{}", getpid(), i + 1)
                              : fmt::format("local-{}-w{}-r{}", getpid(), i + 1, s.incarnation);
    s.log = fmt::format("{}/worker-{}.log", logs_, i + 1);
    WorkerOptions wo = r_.worker;
    wo.worker_id = s.id;
    DdsArgs d = r_.dds;
    // Worker i uses DIR/worker-<i>/ if make-certs made it, else the shared DIR/worker/.
    if (!d.security_dir.empty() && d.security_identity.empty()) {
      const std::string own = fmt::format("worker-{}", i + 1);
      d.security_identity =
          std::filesystem::exists(d.security_dir + "/" + own) ? own : std::string("worker");
    }
    std::vector<std::string> argv = {"/proc/self/exe", "--log-format",
                                     std::string(ToString(logging::Format())), "worker"};
    AppendFlags(wo, argv);
    AppendFlags(d, argv);
    ChildProcess::Options po;
    po.log_path = s.log;
    po.append_log = s.incarnation > 0;
    s.proc = std::make_unique<ChildProcess>(std::move(argv), po);
  }

  void Watch() {
    while (!done_.load()) {
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
      int alive = 0;
      for (std::size_t i = 0; i < slots_.size() && !done_.load(); ++i) {
        Slot& s = slots_[i];
        if (s.proc->running()) {
          ++alive;
          continue;
        }
        const int code = s.proc->exit_code().value_or(-1);
        if (code == 0 || s.incarnation < 0) continue;  // stopped by the coordinator
        const std::string last = LastLine(s.proc->log());
        {
          std::lock_guard lock(mutex_);
          last_error_ = fmt::format("worker {} exited with code {}: {}", s.id, code, last);
        }
        if (restarts_left_ > 0) {
          --restarts_left_;
          logging::Event(
              "warn", "train", "worker_restart",
              fmt::format("{}; restarting it ({} restart(s) left)", last_error(), restarts_left_),
              {{"worker_id", s.id}, {"exit_code", code}, {"log", s.log}});
          ++s.incarnation;
          Start(i);
          ++alive;
        } else {
          logging::Event("error", "train", "worker_lost",
                         fmt::format("{}; no restart left", last_error()),
                         {{"worker_id", s.id}, {"exit_code", code}, {"log", s.log}});
          s.incarnation = -1;  // counted once
        }
      }
      if (alive == 0 && !done_.load()) {
        failed_.store(true);
        coordinator_.Stop();
        return;
      }
    }
  }

  const TrainingRequest& r_;
  Coordinator& coordinator_;
  int restarts_left_;
  std::string logs_;
  std::vector<Slot> slots_;
  std::atomic<bool> done_{false}, failed_{false};
  std::mutex mutex_;
  std::string last_error_;
  std::thread thread_;
};

// The workers of `train --workers N --threads`: threads of this process, each a Worker
// on its own in-process transport of `hub`, the coordinator's. A worker that throws, or
// gives up on the coordinator (coordinator_timeout_s), ends its thread; when the last one
// ends so, not told to stop by the coordinator, the coordinator is stopped and the run
// fails with the reason. No restarts: a thread's failure is this process's.
class LocalThreads final : public LocalPool {
 public:
  LocalThreads(const TrainingRequest& r, const std::shared_ptr<InProcHub>& hub,
               Coordinator& coordinator)
      : coordinator_(coordinator), alive_(r.workers) {
    for (int i = 0; i < r.workers; ++i) {
      transports_.push_back(
          MakeInProcTransport(hub, InProcOptions(r.coordinator.run_id, TransportRole::kWorker)));
      WorkerOptions wo = r.worker;
      wo.worker_id = fmt::format("thread-{}-w{}", getpid(), i + 1);
      wo.quiet = true;
      workers_.push_back(std::make_unique<Worker>(*transports_.back(), wo));
    }
    for (auto& w : workers_) threads_.emplace_back([this, w = w.get()] { RunOne(*w); });
  }
  ~LocalThreads() override { Finish(); }

  void Finish() override {
    finishing_.store(true);
    for (auto& w : workers_) w->Stop();
    for (auto& t : threads_)
      if (t.joinable()) t.join();
  }
  bool failed() const override { return failed_.load(); }
  std::string last_error() override {
    std::lock_guard lock(mutex_);
    return last_error_;
  }
  int restarts() const override { return 0; }

 private:
  void RunOne(Worker& w) {
    std::string error;
    try {
      const bool told_to_stop = w.Run().stopped_by_coordinator;
      if (!told_to_stop)
        error = "a worker gave up on the coordinator, unheard for coordinator_timeout_s";
    } catch (const std::exception& e) {
      error = e.what();
    } catch (...) {
      error = "an unknown exception";
    }
    const bool lost = !error.empty() && !finishing_.load();
    if (lost) {
      std::lock_guard lock(mutex_);
      last_error_ = error;
      logging::Event("error", "train", "worker_lost", fmt::format("worker thread: {}", error));
    }
    // The last thread ended without the coordinator's stop: nobody is left to work.
    if (--alive_ == 0 && lost) {
      failed_.store(true);
      coordinator_.Stop();
    }
  }

  Coordinator& coordinator_;
  std::atomic<int> alive_;
  std::atomic<bool> finishing_{false}, failed_{false};
  std::vector<std::unique_ptr<Transport>> transports_;
  std::vector<std::unique_ptr<Worker>> workers_;
  std::vector<std::thread> threads_;
  std::mutex mutex_;
  std::string last_error_;
};

}  // namespace

std::unique_ptr<LocalPool> StartLocalWorkers(const TrainingRequest& r, Coordinator& coordinator,
                                             const std::shared_ptr<InProcHub>& hub) {
  if (hub) return std::make_unique<LocalThreads>(r, hub, coordinator);
  return std::make_unique<LocalWorkers>(r, coordinator);
}

}  // namespace hhadp::cli
