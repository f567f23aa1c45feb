#include "trainer/distributed/path_schedule.h"

#include <algorithm>

namespace hhadp {
namespace {

class SyncSchedule final : public PathSchedule {
 public:
  SyncSchedule(const PathScheduleOptions& o, const ValueTable& table, ApplyFn apply)
      : o_(o),
        table_(table),
        apply_(std::move(apply)),
        next_(o.first_path),
        applied_(o.first_path) {}

  void Refill(LeaseBook& book, std::size_t) override {
    if (round_end_ <= round_first_ && next_ < o_.end_path) StartRound(book);
  }
  std::uint64_t lease_version() const override { return round_version_; }
  bool Stale(std::uint64_t path, std::uint64_t version) const override {
    // Only the current round's table counts, whatever the worker.
    return version != round_version_ || path < round_first_ || path >= round_end_;
  }
  void Accept(const std::string& worker_id, wire::PathObservations&& r) override {
    const std::uint64_t id = r.path_id;
    round_results_.emplace(id, Held{worker_id, std::move(r)});
  }
  bool Advance(LeaseBook& book) override {
    if (round_end_ <= round_first_ || round_results_.size() < round_end_ - round_first_)
      return false;
    // In path-id order (std::map is ordered): deterministic whatever the arrival.
    for (auto& [path, held] : round_results_) apply_(held.worker_id, held.result);
    round_results_.clear();
    applied_ = round_end_;
    round_first_ = round_end_ = next_;
    if (next_ < o_.end_path) StartRound(book);
    return true;
  }
  bool Finished(const LeaseBook& book) const override {
    return next_ >= o_.end_path && book.waiting() == 0 && book.outstanding() == 0 &&
           round_results_.empty();
  }
  // Only whole rounds are in the table; a partial round is recomputed after a resume.
  std::uint64_t resume_next_path() const override { return applied_; }
  std::vector<std::uint64_t> ResumePending(const LeaseBook&) const override { return {}; }
  void Restore(std::uint64_t next_path, const std::vector<std::uint64_t>&, LeaseBook&) override {
    next_ = applied_ = round_first_ = round_end_ = next_path;
  }

 private:
  struct Held {
    std::string worker_id;
    wire::PathObservations result;
  };
  void StartRound(LeaseBook& book) {
    round_first_ = next_;
    round_end_ = std::min(o_.end_path, next_ + o_.round_paths);
    round_version_ = table_.version();
    book.Enqueue(round_first_, round_end_ - round_first_);
    next_ = round_end_;
  }

  PathScheduleOptions o_;
  const ValueTable& table_;
  ApplyFn apply_;
  std::uint64_t next_;     // next path id not yet enqueued
  std::uint64_t applied_;  // first path id not in the table
  std::uint64_t round_first_ = 0, round_end_ = 0, round_version_ = 0;
  std::map<std::uint64_t, Held> round_results_;
};

class AsyncSchedule final : public PathSchedule {
 public:
  AsyncSchedule(const PathScheduleOptions& o, const ValueTable& table, ApplyFn apply)
      : o_(o), table_(table), apply_(std::move(apply)), next_(o.first_path) {}

  void Refill(LeaseBook& book, std::size_t workers) override {
    // A window of waiting paths a little larger than what the workers can take.
    const std::uint64_t want = 4ull * o_.max_lease_paths * std::max<std::size_t>(1, workers);
    while (next_ < o_.end_path && book.waiting() < want) book.EnqueueOne(next_++);
  }
  std::uint64_t lease_version() const override { return table_.version(); }
  bool Stale(std::uint64_t, std::uint64_t version) const override {
    return table_.version() - std::min(table_.version(), version) > o_.max_staleness;
  }
  void Accept(const std::string& worker_id, wire::PathObservations&& r) override {
    apply_(worker_id, r);
  }
  bool Advance(LeaseBook&) override { return false; }
  bool Finished(const LeaseBook& book) const override {
    return next_ >= o_.end_path && book.waiting() == 0 && book.outstanding() == 0;
  }
  std::uint64_t resume_next_path() const override { return next_; }
  std::vector<std::uint64_t> ResumePending(const LeaseBook& book) const override {
    return book.Pending();
  }
  void Restore(std::uint64_t next_path, const std::vector<std::uint64_t>& pending,
               LeaseBook& book) override {
    next_ = next_path;
    for (std::uint64_t p : pending) book.EnqueueOne(p);
  }

 private:
  PathScheduleOptions o_;
  const ValueTable& table_;
  ApplyFn apply_;
  std::uint64_t next_;
};

}  // namespace

std::unique_ptr<PathSchedule> MakeSyncSchedule(const PathScheduleOptions& o, const ValueTable& t,
                                               PathSchedule::ApplyFn apply) {
  return std::make_unique<SyncSchedule>(o, t, std::move(apply));
}

std::unique_ptr<PathSchedule> MakeAsyncSchedule(const PathScheduleOptions& o, const ValueTable& t,
                                                PathSchedule::ApplyFn apply) {
  return std::make_unique<AsyncSchedule>(o, t, std::move(apply));
}

}  // namespace hhadp
