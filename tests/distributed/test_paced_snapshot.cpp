// PacedSnapshot (trainer/distributed/coordinator.h): a large snapshot goes out in windows, the
// next one only when the transport reports the chunks acknowledged or the window
// timed out; every chunk arrives once, in order.
#include <gtest/gtest.h>

#include "trainer/distributed/coordinator.h"

namespace hhadp {
namespace {

// The in-process transport with a switch for "acknowledged".
class AckSwitch final : public Transport {
 public:
  explicit AckSwitch(std::unique_ptr<Transport> inner) : t_(std::move(inner)) {}
  bool acked = true;
  int chunks_published = 0;
  void publish(const wire::RunAnnouncement& m) override { t_->publish(m); }
  void publish(const wire::WorkRequest& m) override { t_->publish(m); }
  void publish(const wire::Lease& m) override { t_->publish(m); }
  void publish(const wire::ObservationBatch& m) override { t_->publish(m); }
  void publish(const wire::TableChunk& m) override {
    ++chunks_published;
    t_->publish(m);
  }
  void publish(const wire::Heartbeat& m) override { t_->publish(m); }
  void publish(const wire::Control& m) override { t_->publish(m); }
  void take(std::vector<wire::RunAnnouncement>& o) override { t_->take(o); }
  void take(std::vector<wire::WorkRequest>& o) override { t_->take(o); }
  void take(std::vector<wire::Lease>& o) override { t_->take(o); }
  void take(std::vector<wire::ObservationBatch>& o) override { t_->take(o); }
  void take(std::vector<wire::TableChunk>& o) override { t_->take(o); }
  void take(std::vector<wire::Heartbeat>& o) override { t_->take(o); }
  void take(std::vector<wire::Control>& o) override { t_->take(o); }
  void wait(std::chrono::milliseconds timeout) override { t_->wait(timeout); }
  bool table_chunks_acknowledged() override { return acked; }
  int matched_peers() const override { return t_->matched_peers(); }
  std::string participant_id() const override { return t_->participant_id(); }
  TransportStats stats() const override { return t_->stats(); }
  std::string vendor() const override { return "ackswitch"; }

 private:
  std::unique_ptr<Transport> t_;
};

TransportOptions Opts(TransportRole role) {
  TransportOptions o;
  o.in_process = true;
  o.run_id = "paced";
  o.role = role;
  return o;
}

TEST(PacedSnapshot, WindowsWaitForAcknowledgementOrTimeoutAndDeliverEveryChunkOnce) {
  auto hub = MakeInProcHub();
  AckSwitch coord(MakeInProcTransport(hub, Opts(TransportRole::kCoordinator)));
  auto worker = MakeInProcTransport(hub, Opts(TransportRole::kWorker));
  const std::size_t cells = 10 * kTableChunkEntries + 7;  // 11 chunks
  std::vector<CellEntry> entries(cells);
  for (std::size_t c = 0; c < cells; ++c) entries[c] = {c, 2.0 * static_cast<double>(c), 1};
  PacedSnapshot snap(entries, 42, /*window_chunks=*/4, /*window_timeout_s=*/1.0);
  EXPECT_EQ(snap.chunk_count(), 11u);

  coord.acked = false;
  EXPECT_FALSE(snap.Poll(coord, "paced", 0.0));  // the first window never waits
  EXPECT_EQ(coord.chunks_published, 4);
  EXPECT_FALSE(snap.Poll(coord, "paced", 0.5));  // not acknowledged, not timed out
  EXPECT_EQ(coord.chunks_published, 4);
  coord.acked = true;
  EXPECT_FALSE(snap.Poll(coord, "paced", 0.6));
  EXPECT_EQ(coord.chunks_published, 8);
  coord.acked = false;
  EXPECT_TRUE(snap.Poll(coord, "paced", 1.7));  // timed out: sent anyway, counted
  EXPECT_EQ(coord.chunks_published, 11);
  EXPECT_EQ(snap.windows(), 3u);
  EXPECT_EQ(snap.windows_timed_out(), 1u);
  EXPECT_TRUE(snap.Poll(coord, "paced", 1.8));  // done: publishes nothing more
  EXPECT_EQ(coord.chunks_published, 11);

  std::vector<wire::TableChunk> got;
  worker->take(got);
  ASSERT_EQ(got.size(), 11u);
  std::size_t n = 0;
  for (std::uint32_t i = 0; i < got.size(); ++i) {
    EXPECT_EQ(got[i].chunk_index, i);
    EXPECT_EQ(got[i].chunk_count, 11u);
    EXPECT_TRUE(got[i].snapshot);
    EXPECT_EQ(got[i].to_version, 42u);
    for (std::size_t k = 0; k < got[i].cells.size(); ++k, ++n) {
      EXPECT_EQ(got[i].cells[k], n);
      EXPECT_EQ(got[i].values[k], 2.0 * static_cast<double>(n));
    }
  }
  EXPECT_EQ(n, cells);
}

TEST(PacedSnapshot, SmallSnapshotGoesOutInOnePoll) {
  auto hub = MakeInProcHub();
  AckSwitch coord(MakeInProcTransport(hub, Opts(TransportRole::kCoordinator)));
  coord.acked = false;
  PacedSnapshot snap({{3, 1.5, 2}}, 7);
  EXPECT_TRUE(snap.Poll(coord, "paced", 0.0));
  EXPECT_EQ(coord.chunks_published, 1);
}

}  // namespace
}  // namespace hhadp
