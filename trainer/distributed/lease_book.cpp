#include "trainer/distributed/lease_book.h"

namespace hhadp {

void LeaseBook::Enqueue(std::uint64_t first, std::uint64_t count) {
  for (std::uint64_t p = first; p < first + count; ++p) EnqueueOne(p);
}

void LeaseBook::EnqueueOne(std::uint64_t path_id) {
  if (!done_.count(path_id) && !owner_.count(path_id)) queue_.insert(path_id);
}

LeaseGrant LeaseBook::Grant(const std::string& worker_id, std::uint32_t max_paths,
                            std::int64_t now_ms, std::int64_t lease_timeout_ms) {
  LeaseGrant g;
  if (queue_.empty() || max_paths == 0) return g;
  g.lease_id = next_lease_id_++;
  g.worker_id = worker_id;
  g.deadline_ms = now_ms + lease_timeout_ms;
  while (!queue_.empty() && g.path_ids.size() < max_paths) {
    const std::uint64_t p = *queue_.begin();
    queue_.erase(queue_.begin());
    owner_[p] = {worker_id, g.lease_id, g.deadline_ms};
    g.path_ids.push_back(p);
  }
  ++stats_.granted;
  return g;
}

bool LeaseBook::Accept(const std::string& worker_id, std::uint64_t lease_id,
                       std::uint64_t path_id) {
  if (done_.count(path_id)) {
    ++stats_.duplicates;
    return false;
  }
  const auto it = owner_.find(path_id);
  if (it == owner_.end() || it->second.worker_id != worker_id) {
    // Either never leased, or re-leased to someone else after this worker's
    // lease expired: the current holder's result is the one that counts.
    ++stats_.unknown;
    return false;
  }
  if (it->second.lease_id != lease_id) {
    // The worker was granted the path again under a newer lease (its old one
    // expired), or the sample is forged: only the live lease's result counts.
    ++stats_.wrong_lease;
    return false;
  }
  owner_.erase(it);
  done_.insert(path_id);
  ++stats_.accepted;
  return true;
}

bool LeaseBook::Holds(const std::string& worker_id, std::uint64_t lease_id,
                      std::uint64_t path_id) const {
  const auto it = owner_.find(path_id);
  return it != owner_.end() && it->second.worker_id == worker_id && it->second.lease_id == lease_id;
}

bool LeaseBook::Release(const std::string& worker_id, std::uint64_t lease_id,
                        std::uint64_t path_id) {
  const auto it = owner_.find(path_id);
  if (it == owner_.end() || it->second.worker_id != worker_id || it->second.lease_id != lease_id)
    return false;
  owner_.erase(it);
  queue_.insert(path_id);
  ++stats_.released;
  ++stats_.reissued_paths;
  return true;
}

std::vector<std::uint64_t> LeaseBook::ExpireLeases(std::int64_t now_ms) {
  std::vector<std::uint64_t> expired;
  for (auto it = owner_.begin(); it != owner_.end();) {
    if (it->second.deadline_ms <= now_ms) {
      expired.push_back(it->first);
      queue_.insert(it->first);
      it = owner_.erase(it);
    } else {
      ++it;
    }
  }
  stats_.reissued_paths += expired.size();
  return expired;
}

std::vector<std::uint64_t> LeaseBook::DropWorker(const std::string& worker_id) {
  std::vector<std::uint64_t> dropped;
  for (auto it = owner_.begin(); it != owner_.end();) {
    if (it->second.worker_id == worker_id) {
      dropped.push_back(it->first);
      queue_.insert(it->first);
      it = owner_.erase(it);
    } else {
      ++it;
    }
  }
  stats_.reissued_paths += dropped.size();
  return dropped;
}

std::vector<std::uint64_t> LeaseBook::Pending() const {
  std::vector<std::uint64_t> out(queue_.begin(), queue_.end());
  for (const auto& [p, o] : owner_) out.push_back(p);
  return out;
}

void LeaseBook::ForgetDoneBelow(std::uint64_t below) {
  done_.erase(done_.begin(), done_.lower_bound(below));
}

}  // namespace hhadp
