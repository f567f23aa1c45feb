// DDS-Security, per vendor, across real processes (transport_probe chatter), with the
// per-role permissions of deploy/security/make-certs.sh:
//  * a coordinator and a worker holding certificates of one CA exchange every message
//    their roles need;
//  * a participant without security, or with valid credentials from ANOTHER CA, sees no
//    sample of any topic and delivers none;
//  * a participant holding a worker certificate cannot publish Control, TableChunk, Lease
//    or RunAnnouncement such that anything reaches a coordinator or a worker, and an
//    operator certificate publishes Control only;
//  * credentials that do not fit (another CA, a grant without the role's topics) are an
//    InputError of one line, and only a participant created secured says it is secured.
// The negative cases run the exact code path of the positive one, and the probe's own
// heartbeats (which every role may send) arrive, so "nothing arrived" means refusal,
// not a broken test.
#include <gtest/gtest.h>

#include <cstdlib>
#include <map>
#include <regex>
#include <set>

#include "common/error.h"
#include "tests/transport/test_util.h"
#include "transport/internal.h"
#include "transport/transport.h"

namespace hhadp::test {
namespace {

using transport_internal::Topic;

std::string CertRoot() {
  static const std::string root =
      (std::filesystem::temp_directory_path() / ("hhadp-certs-" + std::to_string(::getpid())))
          .string();
  return root;
}

const std::string& Ours() {
  static const std::string dir = CertRoot() + "/ours";
  return dir;
}

// "Heartbeat" for hhadp_Heartbeat: how transport_probe names topics.
std::string ShortName(Topic t) {
  return std::string(transport_internal::Info(t).topic_name).substr(6);
}

// What transport_probe --mode chatter printed.
struct ProbeReport {
  std::map<std::string, long> heard;      // per topic its role reads
  std::map<std::string, long> published;  // per topic it published on (rounds)
  std::set<std::string> refused;          // topics whose writer the middleware refused
  long heartbeats = -1;                   // heartbeats from other sender ids
  bool secured = false;                   // "ready (DDS-Security)"
};

ProbeReport ParseReport(const std::string& log) {
  ProbeReport r;
  std::istringstream in(log);
  static const std::regex heard(R"(^heard (\w+) (\d+)$)"), published(R"(^published (\w+) (\d+)$)"),
      refused(R"(^refused (\w+)$)"), total(R"(^heard (\d+)$)");
  for (std::string line; std::getline(in, line);) {
    std::smatch m;
    if (std::regex_match(line, m, heard)) r.heard[m[1]] = std::stol(m[2]);
    if (std::regex_match(line, m, published)) r.published[m[1]] = std::stol(m[2]);
    if (std::regex_match(line, m, refused)) r.refused.insert(m[1]);
    if (std::regex_match(line, m, total)) r.heartbeats = std::stol(m[1]);
    if (line == "ready (DDS-Security)") r.secured = true;
  }
  return r;
}

// A participant of this process: publishes one sample of each topic its role publishes
// every 100 ms (when asked to), and counts per topic the samples the probe (any
// participant not of this process) and the other local participants send.
struct Local {
  std::unique_ptr<Transport> t;
  TransportRole role;
  bool chatty = true;
  std::set<std::string> locals;           // participant ids of this process's participants
  std::map<Topic, long> heard;            // from the probe
  std::map<Topic, long> heard_of_locals;  // from the other local participants
  long probe_heartbeats = 0;              // heartbeats with the probe's sender_id
  std::uint64_t round = 0;

  template <class M>
  void Hear(const std::string& probe) {
    std::vector<M> got;
    t->take(got);
    for (const M& m : got) {
      if (m.sender == t->participant_id()) continue;  // its own samples come back too
      ++(locals.count(m.sender) ? heard_of_locals : heard)[transport_internal::TopicOf<M>()];
      if constexpr (std::is_same_v<M, wire::Heartbeat>)
        probe_heartbeats += m.sender_id == probe ? 1 : 0;
    }
  }
  void Pump(const std::string& probe) {
    Hear<wire::RunAnnouncement>(probe);
    Hear<wire::WorkRequest>(probe);
    Hear<wire::Lease>(probe);
    Hear<wire::ObservationBatch>(probe);
    Hear<wire::TableChunk>(probe);
    Hear<wire::Heartbeat>(probe);
    Hear<wire::Control>(probe);
  }
  void Publish(const std::string& run) {
    ++round;
    if (!chatty) return;
    auto pub = [&](Topic topic, const auto& m) {
      if (transport_internal::Publishes(role, topic)) t->publish(m);
    };
    pub(Topic::kRunAnnouncement, MakeAnnouncement(run, round));
    pub(Topic::kWorkRequest, MakeWorkRequest(run, round));
    pub(Topic::kLease, MakeLease(run, round));
    pub(Topic::kObservationBatch, MakeObservations(run, round, 8));
    pub(Topic::kTableChunk, MakeChunk(run, round, 8));
    wire::Heartbeat hb = MakeHeartbeat(run, round);
    hb.sender_id = role == TransportRole::kCoordinator ? "coordinator" : "local-worker";
    pub(Topic::kHeartbeat, hb);
    pub(Topic::kControl, MakeControl(run, round));
  }
  long Heard(Topic topic) const {
    const auto it = heard.find(topic);
    return it == heard.end() ? 0 : it->second;
  }
};

class Security : public ::testing::TestWithParam<std::string> {
 protected:
  // The credentials: ours (one grant per role) and another CA's. A failure here fails
  // every test (SetUp), rather than skipping them.
  static void SetUpTestSuite() {
    const std::string script = HHADP_MAKE_CERTS;
    command_ = "bash " + script + " " + Ours() +
               " coordinator worker worker-1 operator >/dev/null" + " && bash " + script + " " +
               CertRoot() + "/foreign worker:intruder >/dev/null" + " && bash " + script + " " +
               CertRoot() + "/forger coordinator:worker >/dev/null";
    certs_made_ = std::system(command_.c_str()) == 0 && MakeForged();
  }
  // Our worker's certificate and key with governance and permissions signed by another
  // permissions CA (the forger's), which grant CN=worker the coordinator's topics: what
  // a worker certificate holder can make to get past its own middleware's checks.
  static bool MakeForged() {
    namespace fs = std::filesystem;
    const fs::path forged = Forged(), forger = CertRoot() + "/forger";
    std::error_code ec;
    fs::create_directories(forged / "worker", ec);
    for (const auto& [from, to] : std::vector<std::pair<fs::path, fs::path>>{
             {Ours() + "/identity_ca.pem", forged / "identity_ca.pem"},
             {Ours() + "/worker/cert.pem", forged / "worker/cert.pem"},
             {Ours() + "/worker/key.pem", forged / "worker/key.pem"},
             {forger / "permissions_ca.pem", forged / "permissions_ca.pem"},
             {forger / "governance.p7s", forged / "governance.p7s"},
             {forger / "permissions.p7s", forged / "permissions.p7s"}}) {
      if (!ec) fs::copy_file(from, to, fs::copy_options::overwrite_existing, ec);
    }
    return !ec;
  }
  static std::string Forged() { return CertRoot() + "/forged"; }
  static void TearDownTestSuite() { std::filesystem::remove_all(CertRoot()); }
  void SetUp() override { ASSERT_TRUE(certs_made_) << command_; }

  int domain_ = UniqueDomain();
  std::string run_ = UniqueRun("sec");

  // A secured participant of this process with identity `identity` of our CA.
  Local MakeLocal(TransportRole role, const std::string& identity, bool chatty = true) {
    TransportOptions o = LoopbackOptions(GetParam(), run_, domain_, role, identity);
    o.security = SecurityFromCertDir(Ours(), identity);
    return Local{MakeTransport(o), role, chatty, {}, {}, {}, 0, 0};
  }

  // transport_probe chatter as `name` (its identity in `security_dir`; "" = no security).
  std::vector<std::string> ProbeArgs(const std::string& name, const std::string& role,
                                     const std::string& security_dir, const std::string& publish,
                                     const std::string& seconds, long exit_when_heard) {
    std::vector<std::string> args = {HHADP_TRANSPORT_PROBE,
                                     "--mode",
                                     "chatter",
                                     "--vendor",
                                     GetParam(),
                                     "--domain",
                                     std::to_string(domain_),
                                     "--run",
                                     run_,
                                     "--name",
                                     name,
                                     "--role",
                                     role,
                                     "--publish",
                                     publish,
                                     "--seconds",
                                     seconds,
                                     "--exit-when-heard",
                                     std::to_string(exit_when_heard)};
    const TransportOptions lo =
        LoopbackOptions(GetParam(), run_, domain_, TransportRole::kObserver);
    if (!lo.participant_profile.empty()) {
      args.insert(args.end(), {"--participant-file", lo.participant_profiles_file,
                               "--participant-profile", lo.participant_profile});
    }
    if (!lo.cyclone_config_uri.empty())
      args.insert(args.end(), {"--cyclone-uri", lo.cyclone_config_uri});
    if (!security_dir.empty()) args.insert(args.end(), {"--security-dir", security_dir});
    return args;
  }

  // Runs the probe while the local participants publish and listen; its report. A
  // listener (another probe, started first and running `listener_seconds`) reports in
  // *listener_report: Cyclone gives every participant of a domain in one process the
  // security configuration of the first (docs/DDS.md, vendor note 10), so a second
  // identity needs a process of its own.
  ProbeReport Run(const std::vector<std::string>& probe_args, const std::string& probe_name,
                  std::vector<Local*> locals, const std::vector<std::string>& listener_args = {},
                  ProbeReport* listener_report = nullptr) {
    for (Local* l : locals)
      for (const Local* other : locals) l->locals.insert(other->t->participant_id());
    std::unique_ptr<ChildProcess> listener;
    if (!listener_args.empty())
      listener = std::make_unique<ChildProcess>(listener_args, ScratchLog("listener"));
    const auto t0 = Clock::now();
    ChildProcess probe(probe_args, ScratchLog("probe"));
    auto next = Clock::now();
    while (probe.running() && Clock::now() - t0 < 40s) {
      if (Clock::now() >= next) {
        for (Local* l : locals) l->Publish(run_);
        next += 100ms;
      }
      locals.front()->t->wait(20ms);
      for (Local* l : locals) l->Pump(probe_name);
    }
    EXPECT_EQ(probe.WaitOrKill(5000ms), 0) << probe.log();
    const std::string log = probe.log();
    std::printf("%s probe %s after %.1f s:\n%s", GetParam().c_str(), probe_name.c_str(),
                std::chrono::duration<double>(Clock::now() - t0).count(), log.c_str());
    if (listener) {
      EXPECT_EQ(listener->WaitOrKill(15000ms), 0) << listener->log();
      std::printf("%s listener:\n%s", GetParam().c_str(), listener->log().c_str());
      if (listener_report) *listener_report = ParseReport(listener->log());
    }
    return ParseReport(log);
  }

  static std::string command_;
  static bool certs_made_;
};

std::string Security::command_;
bool Security::certs_made_ = false;

TEST_P(Security, CoordinatorAndWorkerOfOneCaExchangeEveryMessageOfTheirRoles) {
  Local coordinator = MakeLocal(TransportRole::kCoordinator, "coordinator");
  EXPECT_TRUE(coordinator.t->secured());
  // The probe is the worker; it stops once it heard 3 samples of every topic it reads.
  ProbeReport r =
      Run(ProbeArgs("worker", "worker", Ours(), "role", "30", 3), "worker", {&coordinator});
  EXPECT_TRUE(r.secured);
  for (Topic t : {Topic::kRunAnnouncement, Topic::kLease, Topic::kTableChunk, Topic::kHeartbeat,
                  Topic::kControl})
    EXPECT_GE(r.heard[ShortName(t)], 3) << ShortName(t);
  EXPECT_TRUE(r.refused.empty());
  for (Topic t : {Topic::kWorkRequest, Topic::kObservationBatch, Topic::kHeartbeat})
    EXPECT_GT(coordinator.Heard(t), 0) << ShortName(t);
}

TEST_P(Security, ParticipantWithoutSecuritySeesAndDeliversNoSample) {
  Local coordinator = MakeLocal(TransportRole::kCoordinator, "coordinator");
  // An observer reads and publishes every topic.
  ProbeReport r =
      Run(ProbeArgs("intruder", "observer", "", "all", "6", 0), "intruder", {&coordinator});
  EXPECT_FALSE(r.secured);
  ASSERT_EQ(r.heard.size(), static_cast<std::size_t>(transport_internal::kTopicCount));
  for (const auto& [topic, n] : r.heard) EXPECT_EQ(n, 0) << topic;
  EXPECT_EQ(r.heartbeats, 0);
  for (const auto& [topic, n] : coordinator.heard) EXPECT_EQ(n, 0) << ShortName(topic);
  EXPECT_EQ(coordinator.probe_heartbeats, 0);
}

TEST_P(Security, ParticipantWithCredentialsOfAnotherCaIsIsolated) {
  Local coordinator = MakeLocal(TransportRole::kCoordinator, "coordinator");
  ProbeReport r = Run(ProbeArgs("intruder", "worker", CertRoot() + "/foreign", "role", "6", 0),
                      "intruder", {&coordinator});
  EXPECT_TRUE(r.secured);
  ASSERT_FALSE(r.heard.empty());
  for (const auto& [topic, n] : r.heard) EXPECT_EQ(n, 0) << topic;
  EXPECT_EQ(r.heartbeats, 0);
  for (const auto& [topic, n] : coordinator.heard) EXPECT_EQ(n, 0) << ShortName(topic);
}

// The probe holds a worker certificate and tries the coordinator's topics (the samples
// of an attack: Control stop, a table update to version 2^64-1, leases for the workers it
// heard, another coordinator incarnation). Whether its writer is refused at creation or
// its samples are refused by the readers, none may reach the coordinator (here, silent)
// or a worker (the listener, worker-1). Its heartbeats arrive at both: it is
// authenticated and matched.
TEST_P(Security, WorkerCertificateCannotPublishTheCoordinatorsTopics) {
  Local coordinator = MakeLocal(TransportRole::kCoordinator, "coordinator", false);
  ProbeReport listener;
  ProbeReport r = Run(ProbeArgs("worker", "worker", Ours(),
                                "RunAnnouncement,Lease,TableChunk,Control,Heartbeat", "6", 0),
                      "worker", {&coordinator},
                      ProbeArgs("worker-1", "worker", Ours(), "Heartbeat", "8", 0), &listener);
  EXPECT_TRUE(r.secured);
  EXPECT_TRUE(listener.secured);
  for (Topic t : {Topic::kRunAnnouncement, Topic::kLease, Topic::kTableChunk, Topic::kControl}) {
    const std::string name = ShortName(t);
    EXPECT_TRUE(r.refused.count(name) || r.published.count(name)) << name;
    std::printf(
        "%s: a worker certificate's %s writer was %s\n", GetParam().c_str(), name.c_str(),
        r.refused.count(name) ? "refused at creation" : "created (samples refused remotely)");
    EXPECT_EQ(coordinator.Heard(t), 0) << name;
    EXPECT_EQ(listener.heard[name], 0) << name;
  }
  EXPECT_EQ(r.refused.count("Heartbeat"), 0u);
  EXPECT_GT(coordinator.probe_heartbeats, 0);
  EXPECT_GT(listener.heartbeats, 0);  // the probe's: the coordinator sends none here
}

// The same with permissions it signed itself: its middleware now makes the coordinator's
// writers, but every other participant checks the permissions it presents against the
// permissions CA they trust, so none of its samples (heartbeats included) reaches the
// coordinator or a worker, while theirs reach each other.
TEST_P(Security, WorkerCertificateWithSelfSignedPermissionsDeliversNothing) {
  Local coordinator = MakeLocal(TransportRole::kCoordinator, "coordinator", false);
  ProbeReport listener;
  ProbeReport r =
      Run(ProbeArgs("worker", "coordinator", Forged(), "role", "6", 0), "worker", {&coordinator},
          ProbeArgs("worker-1", "worker", Ours(), "Heartbeat", "8", 0), &listener);
  EXPECT_TRUE(r.secured);
  EXPECT_TRUE(listener.secured);
  for (Topic t : {Topic::kRunAnnouncement, Topic::kLease, Topic::kTableChunk, Topic::kControl,
                  Topic::kHeartbeat}) {
    const std::string name = ShortName(t);
    EXPECT_EQ(r.refused.count(name), 0u) << name << ": its own middleware made the writer";
    EXPECT_GT(r.published[name], 0) << name;
    if (t != Topic::kHeartbeat) {
      EXPECT_EQ(coordinator.Heard(t), 0) << name;
    }
    EXPECT_EQ(listener.heard[name], 0) << name;
  }
  EXPECT_EQ(coordinator.probe_heartbeats, 0);
  EXPECT_EQ(listener.heartbeats, 0);  // the coordinator is silent, the probe refused
  EXPECT_GT(coordinator.Heard(Topic::kHeartbeat), 0);  // worker-1's: the set-up works
  for (const auto& [topic, n] : r.heard) EXPECT_EQ(n, 0) << topic;
}

// An operator may send Control (a coordinator acts on "checkpoint" only; a worker on a
// "stop" from the coordinator it joined only) and nothing else.
TEST_P(Security, OperatorCertificatePublishesControlOnly) {
  Local coordinator = MakeLocal(TransportRole::kCoordinator, "coordinator", false);
  ProbeReport listener;
  ProbeReport r =
      Run(ProbeArgs("operator", "operator", Ours(), "Control,Lease,TableChunk,Heartbeat", "5", 0),
          "operator", {&coordinator}, ProbeArgs("worker-1", "worker", Ours(), "Heartbeat", "7", 0),
          &listener);
  EXPECT_TRUE(r.secured);
  EXPECT_GT(coordinator.Heard(Topic::kControl), 0);
  EXPECT_GT(listener.heard["Control"], 0);
  EXPECT_EQ(listener.heard["Lease"], 0);
  EXPECT_EQ(listener.heard["TableChunk"], 0);
  EXPECT_EQ(listener.heartbeats, 0);  // the operator's are not granted; the coordinator is silent
  EXPECT_EQ(coordinator.probe_heartbeats, 0);
  EXPECT_GT(r.heard["Heartbeat"], 0);  // the listener's, which an operator may read
  for (const char* name : {"Lease", "TableChunk", "Heartbeat"})
    std::printf(
        "%s: an operator certificate's %s writer was %s\n", GetParam().c_str(), name,
        r.refused.count(name) ? "refused at creation" : "created (samples refused remotely)");
}

// Credentials that cannot make the participant are the user's error, in one line: a
// certificate of another CA, and a certificate whose grant lacks the role's topics.
TEST_P(Security, CredentialsThatDoNotFitAreAnInputErrorOfOneLine) {
  auto expect_input_error = [&](TransportOptions o, const std::string& what) {
    try {
      MakeTransport(o);
      ADD_FAILURE() << what << ": the participant was made";
    } catch (const InputError& e) {
      EXPECT_EQ(std::string(e.what()).find('\n'), std::string::npos) << e.what();
      std::printf("%s, %s: %s\n", GetParam().c_str(), what.c_str(), e.what());
    }
  };
  TransportOptions foreign =
      LoopbackOptions(GetParam(), run_, domain_, TransportRole::kWorker, "intruder");
  foreign.security = SecurityFromCertDir(Ours(), "worker");
  foreign.security.identity_cert_pem = CertRoot() + "/foreign/intruder/cert.pem";
  foreign.security.identity_key_pem = CertRoot() + "/foreign/intruder/key.pem";
  expect_input_error(foreign, "certificate of another CA");
  TransportOptions wrong_role =
      LoopbackOptions(GetParam(), run_, domain_, TransportRole::kCoordinator, "operator");
  wrong_role.security = SecurityFromCertDir(Ours(), "operator");
  expect_input_error(wrong_role, "operator certificate as coordinator");
  // Secured is what the participant is: this one is, one without security (in another
  // domain: Cyclone refuses it beside a secured one, vendor note 10) is not.
  Local secured = MakeLocal(TransportRole::kWorker, "worker");
  EXPECT_TRUE(secured.t->secured());
  EXPECT_FALSE(
      MakeTransport(LoopbackOptions(GetParam(), run_, UniqueDomain(), TransportRole::kWorker))
          ->secured());
}

// make-certs.sh gives every identity the grant of its role, the topics the transport of
// that role publishes and reads (transport_internal::Publishes, Subscribes), and refuses
// a name whose role it cannot tell or that is given twice.
TEST(SecurityPermissions, EachIdentityIsGrantedExactlyItsRolesTopics) {
  const std::string dir = CertRoot() + "-grants";
  const std::string script = HHADP_MAKE_CERTS;
  ASSERT_EQ(std::system(("bash " + script + " " + dir +
                         " coordinator worker-3 operator worker:host-1 >/dev/null")
                            .c_str()),
            0);
  const std::string xml = ReadText(dir + "/permissions.xml");
  std::filesystem::remove_all(dir);
  // The topics of <publish> and <subscribe> in the grant of `name`.
  auto granted = [&](const std::string& name, const std::string& what) {
    const auto grant = xml.find("<subject_name>CN=" + name + ",O=hhadp,C=XX</subject_name>");
    EXPECT_NE(grant, std::string::npos) << name;
    const auto begin = xml.find("<" + what + ">", grant);
    const auto end = xml.find("</" + what + ">", begin);
    std::set<std::string> topics;
    static const std::regex topic("<topic>(\\w+)</topic>");
    const std::string part = xml.substr(begin, end - begin);
    for (std::sregex_iterator it(part.begin(), part.end(), topic), e; it != e; ++it)
      topics.insert((*it)[1]);
    return topics;
  };
  auto role_topics = [](TransportRole role, bool publish) {
    std::set<std::string> topics;
    for (int i = 0; i < transport_internal::kTopicCount; ++i) {
      const auto t = static_cast<Topic>(i);
      if (publish ? transport_internal::Publishes(role, t)
                  : transport_internal::Subscribes(role, t))
        topics.insert(transport_internal::Info(t).topic_name);
    }
    return topics;
  };
  const std::vector<std::pair<std::string, TransportRole>> identities = {
      {"coordinator", TransportRole::kCoordinator},
      {"worker-3", TransportRole::kWorker},
      {"operator", TransportRole::kOperator},
      {"host-1", TransportRole::kWorker}};
  for (const auto& [name, role] : identities) {
    EXPECT_EQ(granted(name, "publish"), role_topics(role, true)) << name;
    EXPECT_EQ(granted(name, "subscribe"), role_topics(role, false)) << name;
  }
  // A name without a role, and a name given twice (a subject with two roles' grants).
  for (const char* names : {"coordinator bogus", "worker coordinator:worker"}) {
    EXPECT_NE(std::system(("bash " + script + " " + dir + " " + names + " 2>/dev/null").c_str()), 0)
        << names;
    EXPECT_FALSE(std::filesystem::exists(dir)) << names << ": nothing is written";
  }
}

INSTANTIATE_TEST_SUITE_P(Vendors, Security, ::testing::Values("fastdds", "cyclone"),
                         [](const auto& p) { return p.param; });

}  // namespace
}  // namespace hhadp::test
