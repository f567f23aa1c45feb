#pragma once
// Ctrl-C and SIGTERM stop the coordinator or the worker running in this process.

namespace hhadp {
class Coordinator;
class Worker;
}  // namespace hhadp

namespace hhadp::cli {

// Ctrl-C / SIGTERM call Stop() of `coordinator` and `worker` (either may be null); both
// null: the default handlers again.
void InstallStopSignals(Coordinator* coordinator, Worker* worker);

}  // namespace hhadp::cli
