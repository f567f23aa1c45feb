#pragma once
// Deterministic mutation fuzzing inside GoogleTest. Input i of a run is built from a
// std::mt19937_64 seeded with (seed, i), so any input can be rebuilt alone.
//   HHADP_FUZZ_SEED=S     seed of the run (default kDefaultFuzzSeed; printed at start)
//   HHADP_FUZZ_INPUTS=N   inputs per target instead of the target's default
//   HHADP_FUZZ_INPUTS_<TARGET>=N  the same for one target (e.g. _ANNOUNCEMENT_SMALL)
//   HHADP_FUZZ_ONLY=I     run input I alone, print it and save it to fuzz_input_<target>.bin
// A failing input is printed (escaped) and written raw to fuzz_failure_<target>.bin in
// the working directory; under a sanitizer its seed and index are printed on abort.
#include <gtest/gtest.h>

#include <algorithm>
#include <cctype>
#include <chrono>
#include <csignal>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <random>
#include <string>
#include <typeinfo>
#include <vector>

#include "common/error.h"

#if defined(__SANITIZE_ADDRESS__)
#define HHADP_FUZZ_SANITIZER 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define HHADP_FUZZ_SANITIZER 1
#endif
#endif
#ifdef HHADP_FUZZ_SANITIZER
#include <sanitizer/common_interface_defs.h>
#endif

namespace hhadp::testing {

inline constexpr std::uint64_t kDefaultFuzzSeed = 0x6868616470313331ull;

inline std::uint64_t FuzzEnv(const char* name, std::uint64_t fallback) {
  const char* v = std::getenv(name);
  return v && *v ? std::strtoull(v, nullptr, 0) : fallback;
}

// TOML and JSON pieces that parsers treat specially, and numbers at the edges.
inline const std::vector<std::string>& FuzzTokens() {
  static const std::vector<std::string> tokens = {"\"",
                                                  "'",
                                                  "\"\"\"",
                                                  "'''",
                                                  "[",
                                                  "]",
                                                  "[[",
                                                  "]]",
                                                  "{",
                                                  "}",
                                                  "=",
                                                  ",",
                                                  ".",
                                                  ":",
                                                  "#",
                                                  "\n",
                                                  "\r\n",
                                                  "\r",
                                                  "\t",
                                                  " ",
                                                  "\\",
                                                  "\\u",
                                                  "\\u0000",
                                                  "\\U0010FFFF",
                                                  "\\uD800",
                                                  "inf",
                                                  "-inf",
                                                  "+inf",
                                                  "nan",
                                                  "-nan",
                                                  "+nan",
                                                  "true",
                                                  "false",
                                                  "null",
                                                  "0",
                                                  "-0",
                                                  "-1",
                                                  "1e308",
                                                  "1e309",
                                                  "-1e309",
                                                  "1e-400",
                                                  "4.9e-324",
                                                  "2.2250738585072014e-308",
                                                  "9223372036854775807",
                                                  "9223372036854775808",
                                                  "-9223372036854775808",
                                                  "-9223372036854775809",
                                                  "18446744073709551616",
                                                  "4294967296",
                                                  "2147483648",
                                                  "0x7fffffffffffffff",
                                                  "0o777",
                                                  "0b1",
                                                  "1_000",
                                                  "1979-05-27T07:32:00Z",
                                                  "07:32:00",
                                                  std::string(1, '\0'),
                                                  "\xff",
                                                  "\xc3\x28",
                                                  "\xe2\x82",
                                                  "\xef\xbb\xbf",
                                                  "a.b.c",
                                                  "= []",
                                                  "= {}",
                                                  "= [[]]",
                                                  "[scenario]",
                                                  "[train]",
                                                  "[[track.grade]]",
                                                  "[[track.speed_limit]]",
                                                  "[aggregation]",
                                                  "[learner]",
                                                  "[table]",
                                                  "\"axes\"",
                                                  "{\"axes\":[]}",
                                                  std::string(300, '9'),
                                                  "0." + std::string(400, '1'),
                                                  std::string(4096, 'a'),
                                                  std::string(64, '[')};
  return tokens;
}

// Mutations of `corpus` entries (byte flips, truncation, insertion and deletion of bytes
// and tokens, duplication, splicing) and, one input in 16, fully random text or bytes.
class Mutator {
 public:
  explicit Mutator(std::vector<std::string> corpus) : corpus_(std::move(corpus)) {}

  std::string Make(std::mt19937_64& rng) const {
    if (Below(rng, 16) == 0) return Random(rng);
    std::string s = corpus_[Below(rng, corpus_.size())];
    const std::size_t n = 1 + std::min<std::size_t>(Below(rng, 4), Below(rng, 8));
    for (std::size_t k = 0; k < n; ++k) Mutate(rng, s);
    return s;
  }

 private:
  static std::size_t Below(std::mt19937_64& rng, std::size_t n) {
    return n == 0 ? 0 : static_cast<std::size_t>(rng() % n);
  }
  static const std::string& Token(std::mt19937_64& rng) {
    return FuzzTokens()[Below(rng, FuzzTokens().size())];
  }
  static std::string Bytes(std::mt19937_64& rng, std::size_t n) {
    std::string b(n, '\0');
    for (auto& c : b) c = static_cast<char>(rng());
    return b;
  }
  std::string Random(std::mt19937_64& rng) const {
    const std::size_t n = Below(rng, 512);
    if (Below(rng, 2) == 0) return Bytes(rng, n);
    std::string s;  // tokens, identifiers and printable characters
    while (s.size() < n) {
      if (Below(rng, 3) == 0)
        s += Token(rng);
      else
        s += static_cast<char>(' ' + Below(rng, 95));
    }
    return s;
  }
  void Mutate(std::mt19937_64& rng, std::string& s) const {
    const std::size_t pos = Below(rng, s.size() + 1);
    const std::size_t len = std::min(s.size() - pos, 1 + Below(rng, Below(rng, 2) ? 8 : 256));
    switch (Below(rng, 11)) {
      case 0:  // flip one bit
        if (pos < s.size()) s[pos] = static_cast<char>(s[pos] ^ (1 << Below(rng, 8)));
        break;
      case 1:  // overwrite one byte
        if (pos < s.size()) s[pos] = static_cast<char>(rng());
        break;
      case 2:
        s.resize(pos);
        break;
      case 3:
        s.erase(pos, len);
        break;
      case 4:
        s.insert(pos, Bytes(rng, 1 + Below(rng, 16)));
        break;
      case 5:
      case 6:
        s.insert(pos, Token(rng));
        break;
      case 7: {  // a number (or the word at pos) replaced by a token
        std::size_t b = pos, e = pos;
        while (b > 0 && std::isalnum(static_cast<unsigned char>(s[b - 1]))) --b;
        while (e < s.size() && (std::isalnum(static_cast<unsigned char>(s[e])) || s[e] == '.' ||
                                s[e] == '-' || s[e] == '+'))
          ++e;
        s.replace(b, e - b, Token(rng));
        break;
      }
      case 8:  // a range duplicated elsewhere
        s.insert(Below(rng, s.size() + 1), s.substr(pos, len));
        break;
      case 9: {  // head of this input, tail of another
        const std::string& o = corpus_[Below(rng, corpus_.size())];
        s = s.substr(0, pos) + o.substr(Below(rng, o.size() + 1));
        break;
      }
      default:  // a long run of one character
        s.insert(pos, std::string(1 + Below(rng, 20000), "a9\"[ \\"[Below(rng, 6)]));
        break;
    }
  }
  std::vector<std::string> corpus_;
};

inline std::string FuzzEscape(const std::string& s) {
  std::string out;
  for (unsigned char c : s) {
    if (c == '\n') {
      out += "\\n\n";
    } else if (c == '\\') {
      out += "\\\\";
    } else if (c >= 0x20 && c < 0x7f) {
      out += static_cast<char>(c);
    } else {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\x%02x", c);
      out += buf;
    }
  }
  return out;
}

namespace fuzz_detail {
inline const char* current_target = "";
inline std::uint64_t current_seed = 0, current_index = 0;
inline bool running = false;
inline void OnDeath() {
  if (running)
    std::fprintf(stderr, "\nfuzz %s: died on input %llu of seed %llu (HHADP_FUZZ_ONLY=%llu)\n",
                 current_target, static_cast<unsigned long long>(current_index),
                 static_cast<unsigned long long>(current_seed),
                 static_cast<unsigned long long>(current_index));
}
// A failed assert() or a crash outside the sanitizers still names the input.
inline void OnSignal(int sig) {
  OnDeath();
  std::signal(sig, SIG_DFL);
  std::raise(sig);
}
}  // namespace fuzz_detail

// Runs `check` on `default_count` inputs (HHADP_FUZZ_INPUTS overrides) from `make`.
// `check` returns "" when the input was accepted and the value passed its invariants,
// or what is wrong; throwing InputError is a rejection; any other exception fails.
// Shard k of n runs the k-th n-th of the inputs, so one target can be spread over
// several CTest tests that run side by side.
inline void Fuzz(const char* target, std::uint64_t default_count,
                 const std::function<std::string(std::mt19937_64&)>& make,
                 const std::function<std::string(const std::string&)>& check, int shard = 0,
                 int shards = 1) {
  const std::uint64_t seed = FuzzEnv("HHADP_FUZZ_SEED", kDefaultFuzzSeed);
  std::string per_target = std::string("HHADP_FUZZ_INPUTS_") + target;
  for (auto& c : per_target) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  const std::uint64_t total =
      FuzzEnv(per_target.c_str(), FuzzEnv("HHADP_FUZZ_INPUTS", default_count));
  std::uint64_t first = total * shard / shards, count = total * (shard + 1) / shards - first;
  const bool only = std::getenv("HHADP_FUZZ_ONLY") != nullptr;
  if (only) first = FuzzEnv("HHADP_FUZZ_ONLY", 0), count = 1;
  std::printf("fuzz %s: seed %llu, inputs %llu to %llu\n", target,
              static_cast<unsigned long long>(seed), static_cast<unsigned long long>(first),
              static_cast<unsigned long long>(first + count - 1));
  std::fflush(stdout);
  fuzz_detail::current_target = target;
  fuzz_detail::current_seed = seed;
  fuzz_detail::running = true;
#ifdef HHADP_FUZZ_SANITIZER
  __sanitizer_set_death_callback(&fuzz_detail::OnDeath);
#endif
  std::signal(SIGABRT, &fuzz_detail::OnSignal);
  std::uint64_t accepted = 0;
  double slowest_s = 0;
  const auto start = std::chrono::steady_clock::now();
  for (std::uint64_t i = first; i < first + count; ++i) {
    fuzz_detail::current_index = i;
    std::seed_seq ss{static_cast<std::uint32_t>(seed), static_cast<std::uint32_t>(seed >> 32),
                     static_cast<std::uint32_t>(i), static_cast<std::uint32_t>(i >> 32)};
    std::mt19937_64 rng(ss);
    const std::string input = make(rng);
    if (only) {  // printed and saved before the call, which may not return
      std::printf("input %llu:\n%s\n", static_cast<unsigned long long>(i),
                  FuzzEscape(input).c_str());
      std::fflush(stdout);
      std::ofstream(std::string("fuzz_input_") + target + ".bin", std::ios::binary) << input;
    }
    std::string problem;
    const auto t0 = std::chrono::steady_clock::now();
    try {
      problem = check(input);
      if (problem.empty()) ++accepted;
    } catch (const InputError&) {
    } catch (const std::exception& e) {
      problem = std::string("threw ") + typeid(e).name() + ": " + e.what();
    } catch (...) {
      problem = "threw a non-std exception";
    }
    const double dt = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    slowest_s = std::max(slowest_s, dt);
    if (problem.empty() && dt > 10.0) problem = "took " + std::to_string(dt) + " s (a hang?)";
    if (!problem.empty()) {
      std::ofstream(std::string("fuzz_failure_") + target + ".bin", std::ios::binary) << input;
      ADD_FAILURE() << "fuzz " << target << ": input " << i << " of seed " << seed
                    << " (HHADP_FUZZ_SEED=" << seed << " HHADP_FUZZ_ONLY=" << i << "): " << problem
                    << "\ninput (" << input.size() << " bytes, escaped):\n"
                    << FuzzEscape(input);
      break;
    }
  }
  fuzz_detail::running = false;
  const double total_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::printf("fuzz %s: %llu accepted, %.1f s, slowest input %.3f s\n", target,
              static_cast<unsigned long long>(accepted), total_s, slowest_s);
}

}  // namespace hhadp::testing
