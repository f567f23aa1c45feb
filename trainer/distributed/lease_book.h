#pragma once
// Bookkeeping of sample paths between a coordinator and its workers: which paths
// are waiting, leased (to whom, until when) or done. Pure logic with the clock
// passed in, so every fault case is unit-testable. Guarantees: a path is handed
// out again only after its lease expired or its worker was declared lost, and its
// result is accepted at most once (de-duplicated by path id).
#include <cstdint>
#include <deque>
#include <map>
#include <set>
#include <string>
#include <vector>

namespace hhadp {

struct LeaseGrant {
  std::uint64_t lease_id = 0;
  std::string worker_id;
  std::vector<std::uint64_t> path_ids;
  std::int64_t deadline_ms = 0;
};

struct LeaseStats {
  std::uint64_t granted = 0;         // leases handed out
  std::uint64_t reissued_paths = 0;  // paths put back after an expired lease
  std::uint64_t duplicates = 0;      // results for a path already done
  std::uint64_t unknown = 0;         // results for a path not leased to that worker
  std::uint64_t wrong_lease = 0;     // right worker and path, but another lease id (forged)
  std::uint64_t accepted = 0;        // results accepted
  std::uint64_t released = 0;        // paths put back after a refused (stale) result
};

class LeaseBook {
 public:
  // Adds paths [first, first + count) to the queue of waiting paths.
  void Enqueue(std::uint64_t first, std::uint64_t count);
  void EnqueueOne(std::uint64_t path_id);

  // Grants up to `max_paths` waiting paths (lowest ids first) to a worker.
  // Returns an empty grant when nothing is waiting.
  LeaseGrant Grant(const std::string& worker_id, std::uint32_t max_paths, std::int64_t now_ms,
                   std::int64_t lease_timeout_ms);

  // A worker reports a result. True if the result is to be used: the path is
  // leased to this worker under this lease id and not yet done. A result for an
  // expired lease is refused even if the path has not been re-leased yet: its
  // paths are back in the queue and may be granted at any moment.
  bool Accept(const std::string& worker_id, std::uint64_t lease_id, std::uint64_t path_id);
  // A result of this lease was refused as computed on a table too old: the path
  // goes back to the queue now instead of at the lease's deadline. False (and
  // nothing changes) if the lease does not hold the path.
  bool Release(const std::string& worker_id, std::uint64_t lease_id, std::uint64_t path_id);

  // Leases past their deadline go back to the queue. Returns the paths re-queued.
  std::vector<std::uint64_t> ExpireLeases(std::int64_t now_ms);
  // A worker is gone: all its outstanding paths go back to the queue now.
  std::vector<std::uint64_t> DropWorker(const std::string& worker_id);

  bool IsDone(std::uint64_t path_id) const { return done_.count(path_id) > 0; }
  // Whether this worker holds the path under this lease now.
  bool Holds(const std::string& worker_id, std::uint64_t lease_id, std::uint64_t path_id) const;
  std::size_t waiting() const { return queue_.size(); }
  std::size_t outstanding() const { return owner_.size(); }
  std::size_t done() const { return done_.size(); }
  const LeaseStats& stats() const { return stats_; }
  // Outstanding + waiting path ids (for checkpoints: they must be simulated again).
  std::vector<std::uint64_t> Pending() const;
  // The done set is only needed above the watermark; forget ids below `below`.
  void ForgetDoneBelow(std::uint64_t below);

 private:
  struct Outstanding {
    std::string worker_id;
    std::uint64_t lease_id;
    std::int64_t deadline_ms;
  };
  std::set<std::uint64_t> queue_;               // waiting, ordered
  std::map<std::uint64_t, Outstanding> owner_;  // path -> who holds it
  std::set<std::uint64_t> done_;
  std::uint64_t next_lease_id_ = 1;
  LeaseStats stats_;
};

}  // namespace hhadp
