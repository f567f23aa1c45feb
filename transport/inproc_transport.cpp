// The in-process transport: a hub stands in for a DDS domain inside one process.
//
// Semantics, chosen to match what the DDS transports do so code tested on it
// behaves the same over DDS:
//  * a sample published on a transport is delivered to every transport of the
//    same hub and the same run id (= DDS partition) whose role reads the topic
//    (transport_internal::Subscribes), INCLUDING the publisher itself (DDS also
//    delivers a participant's samples to its own matching readers);
//  * the receiver drops and counts samples whose run_id or schema_version differ
//    from its own (a DDS partition lets a sample with a mismatching run_id through
//    if the publisher stamped it wrongly; so does this);
//  * topics whose writer AND reader profiles in qos.xml are TRANSIENT_LOCAL keep
//    the writer's KEEP_LAST history per key in the hub, and a transport created
//    later receives it (late joiners get the run announcement and the table);
//  * reader histories are unbounded queues (take() drains them), i.e. nothing is
//    ever dropped for lack of room; publish() never blocks beyond a copy per
//    receiver;
//  * `sender` of a received sample is the publishing transport's id, unique per
//    process (32 hex digits, like a DDS participant GUID).
#include <array>
#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <map>
#include <mutex>
#include <string>
#include <tuple>
#include <vector>

#include "common/error.h"
#include "transport/internal.h"

namespace hhadp {

using transport_internal::Admit;
using transport_internal::EndpointQos;
using transport_internal::Info;
using transport_internal::KeyOf;
using transport_internal::kTopicCount;
using transport_internal::StatsCounter;
using transport_internal::Subscribes;
using transport_internal::Topic;
using transport_internal::TopicOf;

class InProcTransport;

// The durable (transient-local) history of one topic: partition -> key -> samples.
template <class M>
using DurableStore = std::map<std::string, std::map<std::string, std::deque<M>>>;

class InProcHub {
 public:
  void attach(InProcTransport* t);
  void detach(InProcTransport* t);
  template <class M>
  void deliver(const InProcTransport& from, const M& m);

 private:
  template <class M>
  void remember(const InProcTransport& from, const M& m);
  template <class M>
  void replay_to(InProcTransport& t);

  std::mutex mutex_;  // order: hub mutex, then a transport's mutex
  std::vector<InProcTransport*> transports_;
  std::tuple<DurableStore<wire::RunAnnouncement>, DurableStore<wire::WorkRequest>,
             DurableStore<wire::Lease>, DurableStore<wire::ObservationBatch>,
             DurableStore<wire::TableChunk>, DurableStore<wire::Heartbeat>,
             DurableStore<wire::Control>>
      durable_;
};

class InProcTransport final : public transport_internal::Dispatching<InProcTransport> {
  friend transport_internal::Dispatching<InProcTransport>;  // calls send() and drain()

 public:
  InProcTransport(std::shared_ptr<InProcHub> hub, const TransportOptions& options)
      : hub_(std::move(hub)), options_(options), id_(NextId()) {
    const std::string file = transport_internal::ResolvedQosFile(options_);
    for (int i = 0; i < kTopicCount; ++i) {
      const auto& info = Info(static_cast<Topic>(i));
      writer_qos_[i] = transport_internal::LoadEndpointQos(file, info.writer_profile, true);
      reader_qos_[i] = transport_internal::LoadEndpointQos(file, info.reader_profile, false);
    }
    hub_->attach(this);
  }
  ~InProcTransport() override { hub_->detach(this); }

  void wait(std::chrono::milliseconds timeout) override {
    std::unique_lock lock(mutex_);
    cv_.wait_for(lock, timeout, [&] { return pending_; });
    pending_ = false;
  }

  int matched_peers() const override;
  TransportStats stats() const override { return stats_.snapshot(); }
  std::string vendor() const override { return std::string(kInProcName); }
  std::string participant_id() const override { return id_; }

  const std::string& partition() const { return options_.run_id; }
  const std::string& id() const { return id_; }
  bool reads(Topic t) const { return Subscribes(options_.role, t); }
  const EndpointQos& writer_qos(Topic t) const { return writer_qos_[static_cast<int>(t)]; }
  const EndpointQos& reader_qos(Topic t) const { return reader_qos_[static_cast<int>(t)]; }

  // Called by the hub (under the hub mutex) for every sample of this partition, with the
  // id of the transport that published it.
  template <class M>
  void receive(const M& m, const std::string& sender) {
    if (!Admit(m, options_.run_id, stats_)) return;
    std::lock_guard lock(mutex_);
    std::get<std::vector<M>>(inbox_).push_back(m);
    std::get<std::vector<M>>(inbox_).back().sender = sender;
    pending_ = true;
    cv_.notify_all();
  }

  void set_peer_count(int n) { peers_.store(n); }

 private:
  template <class M>
  void send(const M& m) {
    hub_->deliver(*this, m);
    stats_.published();
  }

  static std::string NextId() {
    static std::atomic<std::uint64_t> next{1};
    std::array<unsigned char, 16> id{};
    std::uint64_t n = next.fetch_add(1);
    for (std::size_t i = id.size(); i > 8; --i, n >>= 8)
      id[i - 1] = static_cast<unsigned char>(n & 0xffu);
    return transport_internal::GuidHex(id.data(), id.size());
  }

  template <class M>
  void drain(std::vector<M>& out) {
    std::lock_guard lock(mutex_);
    auto& in = std::get<std::vector<M>>(inbox_);
    if (out.empty()) {
      out.swap(in);  // common case: hand over the buffer, no element moves
    } else {
      out.insert(out.end(), std::make_move_iterator(in.begin()), std::make_move_iterator(in.end()));
    }
    in.clear();
  }

  std::shared_ptr<InProcHub> hub_;
  TransportOptions options_;
  std::string id_;  // what receivers see as `sender`
  std::array<EndpointQos, kTopicCount> writer_qos_;
  std::array<EndpointQos, kTopicCount> reader_qos_;
  StatsCounter stats_;
  std::atomic<int> peers_{0};

  std::mutex mutex_;
  std::condition_variable cv_;
  bool pending_ = false;
  std::tuple<std::vector<wire::RunAnnouncement>, std::vector<wire::WorkRequest>,
             std::vector<wire::Lease>, std::vector<wire::ObservationBatch>,
             std::vector<wire::TableChunk>, std::vector<wire::Heartbeat>,
             std::vector<wire::Control>>
      inbox_;
};

int InProcTransport::matched_peers() const {
  return peers_.load();
}

namespace {

// "Matched peers" for the hub: the other transports of the same partition.
void RecountPeers(const std::vector<InProcTransport*>& all) {
  for (InProcTransport* t : all) {
    int n = 0;
    for (const InProcTransport* u : all) {
      if (u != t && u->partition() == t->partition()) ++n;
    }
    t->set_peer_count(n);
  }
}

}  // namespace

template <class M>
void InProcHub::remember(const InProcTransport& from, const M& m) {
  const EndpointQos& q = from.writer_qos(TopicOf<M>());
  if (!q.transient_local) return;
  auto& samples = std::get<DurableStore<M>>(durable_)[from.partition()][KeyOf(m)];
  samples.push_back(m);
  samples.back().sender = from.id();  // replayed to late joiners as from its publisher
  const auto depth = static_cast<std::size_t>(q.keep_all ? q.max_samples_per_instance : q.depth);
  if (depth > 0) {
    while (samples.size() > depth) samples.pop_front();
  }
}

template <class M>
void InProcHub::deliver(const InProcTransport& from, const M& m) {
  std::lock_guard lock(mutex_);
  remember(from, m);
  for (InProcTransport* t : transports_) {
    if (t->partition() == from.partition() && t->reads(TopicOf<M>())) t->receive(m, from.id());
  }
}

template <class M>
void InProcHub::replay_to(InProcTransport& t) {
  constexpr Topic topic = TopicOf<M>();
  if (!t.reads(topic) || !t.reader_qos(topic).transient_local) return;
  const auto& store = std::get<DurableStore<M>>(durable_);
  const auto it = store.find(t.partition());
  if (it == store.end()) return;
  for (const auto& [key, samples] : it->second) {
    for (const M& m : samples) t.receive(m, m.sender);
  }
}

void InProcHub::attach(InProcTransport* t) {
  std::lock_guard lock(mutex_);
  transports_.push_back(t);
  RecountPeers(transports_);
  replay_to<wire::RunAnnouncement>(*t);
  replay_to<wire::WorkRequest>(*t);
  replay_to<wire::Lease>(*t);
  replay_to<wire::ObservationBatch>(*t);
  replay_to<wire::TableChunk>(*t);
  replay_to<wire::Heartbeat>(*t);
  replay_to<wire::Control>(*t);
}

void InProcHub::detach(InProcTransport* t) {
  std::lock_guard lock(mutex_);
  std::erase(transports_, t);
  RecountPeers(transports_);
}

std::shared_ptr<InProcHub> MakeInProcHub() {
  return std::make_shared<InProcHub>();
}

TransportOptions InProcOptions(const std::string& run_id, TransportRole role) {
  TransportOptions o;
  o.in_process = true;
  o.run_id = run_id;
  o.role = role;
  return o;
}

std::unique_ptr<Transport> MakeInProcTransport(std::shared_ptr<InProcHub> hub,
                                               const TransportOptions& options) {
  TransportOptions checked = options;
  checked.in_process = true;
  checked.Validate();
  if (!hub) throw std::invalid_argument("MakeInProcTransport: null hub");
  return std::make_unique<InProcTransport>(std::move(hub), checked);
}

}  // namespace hhadp
