#include "app/stop_signals.h"

#include <signal.h>

#include <atomic>

#include "trainer/distributed/coordinator.h"
#include "worker/worker.h"

namespace hhadp::cli {
namespace {

std::atomic<Coordinator*> g_coordinator{nullptr};
std::atomic<Worker*> g_worker{nullptr};

void OnStopSignal(int) {
  if (auto* c = g_coordinator.load()) c->Stop();
  if (auto* w = g_worker.load()) w->Stop();
}

}  // namespace

void InstallStopSignals(Coordinator* coordinator, Worker* worker) {
  g_coordinator.store(coordinator);
  g_worker.store(worker);
  struct sigaction sa {};
  sa.sa_handler = coordinator || worker ? OnStopSignal : SIG_DFL;
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
}

}  // namespace hhadp::cli
