#pragma once
// How a coordinator hands out sample paths and when their results reach the table:
//   sync  — rounds of `round_paths` paths; every path of round r is simulated on the
//           table as it was after round r−1 and the round's results are applied in
//           path-id order, so the final table is bit-identical whatever the number of
//           workers (docs/DISTRIBUTED.md "Sync mode");
//   async — a window of waiting paths a little larger than the workers can take;
//           results are applied as they arrive if computed on a table at most
//           `max_staleness` versions old.
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "trainer/distributed/lease_book.h"
#include "trainer/learning/value_table.h"
#include "transport/messages.h"

namespace hhadp {

class PathSchedule {
 public:
  // Applies one accepted result to the table (the coordinator's bookkeeping included).
  using ApplyFn = std::function<void(const std::string& worker_id, const wire::PathObservations&)>;

  virtual ~PathSchedule() = default;
  // Queues paths for the workers before leases are granted (`workers`: those known).
  virtual void Refill(LeaseBook& book, std::size_t workers) = 0;
  // The table version a lease granted now is to be simulated on.
  virtual std::uint64_t lease_version() const = 0;
  // Whether a result for `path` computed on table `version` is too old to apply.
  virtual bool Stale(std::uint64_t path, std::uint64_t version) const = 0;
  // An accepted result: applied at once (async) or held for its round (sync).
  virtual void Accept(const std::string& worker_id, wire::PathObservations&& result) = 0;
  // Applies what is ready; true when a sync round was completed (and the next started).
  virtual bool Advance(LeaseBook& book) = 0;
  // Every path of the run applied.
  virtual bool Finished(const LeaseBook& book) const = 0;
  // Where a resumed run starts: the first path not handed out, and the paths that were
  // handed out or queued but are not in the table.
  virtual std::uint64_t resume_next_path() const = 0;
  virtual std::vector<std::uint64_t> ResumePending(const LeaseBook& book) const = 0;
  virtual void Restore(std::uint64_t next_path, const std::vector<std::uint64_t>& pending,
                       LeaseBook& book) = 0;
};

struct PathScheduleOptions {
  std::uint64_t first_path = 0;
  std::uint64_t end_path = 0;        // first_path + iterations
  std::uint32_t round_paths = 32;    // sync
  std::uint64_t max_staleness = 64;  // async
  std::uint32_t max_lease_paths = 4;
};

std::unique_ptr<PathSchedule> MakeSyncSchedule(const PathScheduleOptions& options,
                                               const ValueTable& table,
                                               PathSchedule::ApplyFn apply);
std::unique_ptr<PathSchedule> MakeAsyncSchedule(const PathScheduleOptions& options,
                                                const ValueTable& table,
                                                PathSchedule::ApplyFn apply);

}  // namespace hhadp
