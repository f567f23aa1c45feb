#pragma once
// The local workers of `train --workers N`: worker processes of this binary, or (with
// --threads) threads of this process on the coordinator's in-process hub. They are
// watched: when none is left, the coordinator is stopped and the run fails with the last
// worker's error.
#include <memory>
#include <string>

#include "app/training.h"

namespace hhadp::cli {

class LocalPool {
 public:
  virtual ~LocalPool() = default;
  // After the coordinator's Run(): the workers stop on its stop message, or are ended.
  virtual void Finish() = 0;
  virtual bool failed() const = 0;  // no worker left: the coordinator was stopped
  virtual std::string last_error() = 0;
  virtual int restarts() const = 0;
};

// Starts the local workers of `r` for `coordinator`: threads on `hub` when it is not
// null, else processes.
std::unique_ptr<LocalPool> StartLocalWorkers(const TrainingRequest& r, Coordinator& coordinator,
                                             const std::shared_ptr<InProcHub>& hub);

}  // namespace hhadp::cli
