// DDS-Security, per vendor, across real processes: participants holding
// credentials of the same CA exchange data; a participant without security, or
// with valid credentials from ANOTHER CA, neither receives from nor delivers to
// the secure participant. The negative cases use the exact code path of the
// positive one (heartbeat chatter both ways), so "nothing arrived" means
// isolation, not a broken test.
#include <gtest/gtest.h>

#include <cstdlib>

#include "tests/transport/test_util.h"
#include "transport/internal.h"
#include "transport/transport.h"

namespace hhadp::test {
namespace {

std::string CertRoot() {
  static const std::string root =
      (std::filesystem::temp_directory_path() / ("hhadp-certs-" + std::to_string(::getpid())))
          .string();
  return root;
}

class Security : public ::testing::TestWithParam<std::string> {
 protected:
  static void SetUpTestSuite() {
    const std::string script = HHADP_MAKE_CERTS;
    const std::string root = CertRoot();
    const std::string cmd = "bash " + script + " " + root +
                            "/ours coordinator worker >/dev/null && " + "bash " + script + " " +
                            root + "/foreign intruder >/dev/null";
    ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
  }
  static void TearDownTestSuite() { std::filesystem::remove_all(CertRoot()); }

  struct Result {
    long local_heard = 0;   // heartbeats from the probe seen by the secure participant
    long probe_heard = -1;  // heartbeats from the secure participant seen by the probe
    double seconds = 0;
  };

  // Runs the secure "coordinator" here and a chatter probe with `probe_security_dir`
  // ("" = no security) for at most `probe_seconds`.
  Result Chat(const std::string& probe_security_dir, const std::string& probe_name,
              const std::string& probe_seconds, long exit_when_heard) {
    const int domain = UniqueDomain();
    const std::string run = UniqueRun("sec");
    TransportOptions local =
        LoopbackOptions(GetParam(), run, domain, TransportRole::kObserver, "coordinator");
    local.security = transport_internal::SecurityFromCertDir(CertRoot() + "/ours", "coordinator");
    std::vector<std::string> args = {HHADP_TRANSPORT_PROBE,
                                     "--mode",
                                     "chatter",
                                     "--vendor",
                                     GetParam(),
                                     "--domain",
                                     std::to_string(domain),
                                     "--run",
                                     run,
                                     "--name",
                                     probe_name,
                                     "--seconds",
                                     probe_seconds,
                                     "--exit-when-heard",
                                     std::to_string(exit_when_heard)};
    const TransportOptions lo = LoopbackOptions(GetParam(), run, domain, TransportRole::kObserver);
    if (!lo.participant_profile.empty()) {
      args.insert(args.end(), {"--participant-file", lo.participant_profiles_file,
                               "--participant-profile", lo.participant_profile});
    }
    if (!lo.cyclone_config_uri.empty())
      args.insert(args.end(), {"--cyclone-uri", lo.cyclone_config_uri});
    if (!probe_security_dir.empty())
      args.insert(args.end(), {"--security-dir", probe_security_dir});

    auto secure = MakeTransport(local);
    const auto t0 = Clock::now();
    ChildProcess probe(args, ScratchLog("probe"));
    Result r;
    auto next = Clock::now();
    while (probe.running() && Clock::now() - t0 < 40s) {
      if (Clock::now() >= next) {
        secure->publish(MakeHeartbeat(run, 1));  // sender_id "coordinator"
        next += 100ms;
      }
      secure->wait(20ms);
      std::vector<wire::Heartbeat> got;
      secure->take(got);
      for (const auto& hb : got) r.local_heard += hb.sender_id == probe_name ? 1 : 0;
    }
    EXPECT_EQ(probe.WaitOrKill(5000ms), 0) << probe.log();
    r.seconds = std::chrono::duration<double>(Clock::now() - t0).count();
    const std::string out = probe.log();
    const auto pos = out.rfind("heard ");
    if (pos != std::string::npos) r.probe_heard = std::stol(out.substr(pos + 6));
    return r;
  }
};

TEST_P(Security, ParticipantsWithCredentialsOfOneCaExchange) {
  const Result r = Chat(CertRoot() + "/ours", "worker", "30", 5);
  EXPECT_GE(r.probe_heard, 5);
  EXPECT_GT(r.local_heard, 0);
  std::printf("secure %s exchange established within %.1f s\n", GetParam().c_str(), r.seconds);
}

TEST_P(Security, ParticipantWithoutSecurityIsIsolated) {
  const Result r = Chat("", "intruder", "6", 0);
  EXPECT_EQ(r.probe_heard, 0);
  EXPECT_EQ(r.local_heard, 0);
}

TEST_P(Security, ParticipantWithCredentialsOfAnotherCaIsIsolated) {
  const Result r = Chat(CertRoot() + "/foreign", "intruder", "6", 0);
  EXPECT_EQ(r.probe_heard, 0);
  EXPECT_EQ(r.local_heard, 0);
}

INSTANTIATE_TEST_SUITE_P(Vendors, Security, ::testing::Values("fastdds", "cyclone"),
                         [](const auto& p) { return p.param; });

}  // namespace
}  // namespace hhadp::test
