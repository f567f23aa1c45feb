#include "trainer/distributed/checkpoint.h"

#include <fcntl.h>
#include <openssl/evp.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <memory>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "common/error.h"

namespace hhadp {
namespace {

constexpr char kMagic[8] = {'H', 'H', 'A', 'D', 'P', 'C', 'K', '2'};
constexpr std::size_t kDigestBytes = 32;
constexpr std::uint64_t kMaxHeaderBytes = std::uint64_t{1} << 31;

struct Digest {
  std::unique_ptr<EVP_MD_CTX, decltype(&EVP_MD_CTX_free)> ctx{EVP_MD_CTX_new(), &EVP_MD_CTX_free};
  Digest() { EVP_DigestInit_ex(ctx.get(), EVP_sha256(), nullptr); }
  void Add(const void* p, std::size_t n) { EVP_DigestUpdate(ctx.get(), p, n); }
  std::string Final() {
    unsigned char d[EVP_MAX_MD_SIZE];
    unsigned int len = 0;
    EVP_DigestFinal_ex(ctx.get(), d, &len);
    return std::string(reinterpret_cast<const char*>(d), len);
  }
};

// The bytes of the file, built in memory and checksummed.
class Writer {
 public:
  template <class T>
  void Put(const T& v) {
    Bytes(&v, sizeof v);
  }
  void Bytes(const void* p, std::size_t n) {
    const auto* c = static_cast<const char*>(p);
    out_.insert(out_.end(), c, c + n);
  }
  std::string Finish() {
    Digest d;
    d.Add(out_.data(), out_.size());
    const std::string digest = d.Final();
    out_.insert(out_.end(), digest.begin(), digest.end());
    return std::string(out_.begin(), out_.end());
  }

 private:
  std::vector<char> out_;
};

class Reader {
 public:
  Reader(const std::string& bytes, const std::string& path) : b_(bytes), path_(path) {}
  template <class T>
  T Get() {
    T v;
    Need(sizeof v);
    std::memcpy(&v, b_.data() + at_, sizeof v);
    at_ += sizeof v;
    return v;
  }
  std::string Text(std::uint64_t n) {
    Need(n);
    std::string s = b_.substr(at_, n);
    at_ += n;
    return s;
  }
  std::size_t at() const { return at_; }
  void Need(std::uint64_t n) const {
    if (n > b_.size() - at_) throw InputError(path_ + ": torn checkpoint (file ends early)");
  }

 private:
  const std::string& b_;
  const std::string& path_;
  std::size_t at_ = 0;
};

[[noreturn]] void WriteFailed(const std::string& what, const std::string& path) {
  throw CheckpointWriteError(fmt::format("{} {}: {}", what, path, std::strerror(errno)));
}

void WriteWhole(int fd, const std::string& bytes, const std::string& path) {
  std::size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t n = ::write(fd, bytes.data() + done, bytes.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) WriteFailed("cannot write", path);
    done += static_cast<std::size_t>(n);
  }
}

void FsyncDir(const std::string& dir) {
  const int fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY);
  if (fd < 0) WriteFailed("cannot open directory", dir);
  const int rc = ::fsync(fd);
  ::close(fd);
  if (rc != 0) WriteFailed("cannot fsync directory", dir);
}

std::string ReadAll(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return {};
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

// Parses and verifies a checkpoint's bytes; loads the cells into `table` if given.
CheckpointState Parse(const std::string& bytes, const std::string& path, ValueTable* table) {
  if (bytes.size() < sizeof kMagic + 8 + kDigestBytes ||
      std::memcmp(bytes.data(), kMagic, sizeof kMagic) != 0)
    throw InputError(path + ": not an hhadp checkpoint (bad header)");
  Digest d;
  d.Add(bytes.data(), bytes.size() - kDigestBytes);
  if (d.Final() != bytes.substr(bytes.size() - kDigestBytes))
    throw InputError(path + ": corrupt or torn checkpoint (checksum mismatch)");
  const std::string body = bytes.substr(0, bytes.size() - kDigestBytes);
  Reader r(body, path);
  r.Text(sizeof kMagic);
  const auto header_len = r.Get<std::uint64_t>();
  if (header_len > kMaxHeaderBytes) throw InputError(path + ": corrupt checkpoint header");
  nlohmann::json meta;
  try {
    meta = nlohmann::json::parse(r.Text(header_len));
  } catch (const nlohmann::json::exception&) {
    throw InputError(path + ": corrupt checkpoint header");
  }
  CheckpointState s;
  bool bakf = false;
  try {
    s.run_id = meta.at("run_id").get<std::string>();
    s.scenario_hash = meta.at("scenario_hash").get<std::string>();
    s.config_json = meta.at("config").dump();
    s.mode = meta.at("mode").get<std::string>();
    s.table_version = meta.at("table_version").get<std::uint64_t>();
    s.next_path = meta.at("next_path").get<std::uint64_t>();
    s.pending = meta.at("pending").get<std::vector<std::uint64_t>>();
    s.paths_applied = meta.at("paths_applied").get<std::uint64_t>();
    s.objective_N2 = meta.at("objective_N2").get<std::vector<double>>();
    bakf = meta.at("bakf").get<bool>();
  } catch (const nlohmann::json::exception& e) {
    throw InputError(fmt::format("{}: corrupt checkpoint header ({})", path, e.what()));
  }
  const auto n = r.Get<std::uint64_t>();
  const std::size_t per = 8 + 8 + 4 + (bakf ? sizeof(double) * 4 : 0);
  if (n > (body.size() - r.at()) / per || (body.size() - r.at()) != n * per)
    throw InputError(path + ": corrupt checkpoint (cell count does not match the file)");
  if (table == nullptr) return s;
  if (bakf != table->options().bakf)
    throw InputError(path + ": checkpoint has another stepsize rule (BAKF state)");
  for (std::uint64_t i = 0; i < n; ++i) {
    const auto cell = r.Get<std::uint64_t>();
    const auto value = r.Get<double>();
    const auto visits = r.Get<std::uint32_t>();
    if (cell >= table->cells())
      throw InputError(
          fmt::format("{}: corrupt checkpoint (cell {} outside the table)", path, cell));
    ValueTable::Slot slot = table->Touch(cell);
    *slot.value = value;
    *slot.visits = visits;
    if (bakf) {
      BakfState b;
      b.bias = r.Get<double>();
      b.sq_error = r.Get<double>();
      b.lambda = r.Get<double>();
      b.nu = r.Get<double>();
      *slot.bakf = b;
    }
  }
  return s;
}

}  // namespace

std::string CheckpointPath(const std::string& dir) {
  return dir + "/checkpoint.bin";
}

void WriteCheckpoint(const std::string& dir, const CheckpointState& s, const ValueTable& table) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) throw CheckpointWriteError(fmt::format("cannot create {}: {}", dir, ec.message()));
  std::vector<CellEntry> cells;
  table.Visited(cells);
  const bool bakf = table.options().bakf;
  const nlohmann::json meta = {{"format", "hhadp-checkpoint-2"},
                               {"run_id", s.run_id},
                               {"scenario_hash", s.scenario_hash},
                               {"config", nlohmann::json::parse(s.config_json)},
                               {"mode", s.mode},
                               {"table_version", s.table_version},
                               {"next_path", s.next_path},
                               {"pending", s.pending},
                               {"paths_applied", s.paths_applied},
                               {"objective_N2", s.objective_N2},
                               {"bakf", bakf}};
  const std::string header = meta.dump();
  Writer w;
  w.Bytes(kMagic, sizeof kMagic);
  w.Put(static_cast<std::uint64_t>(header.size()));
  w.Bytes(header.data(), header.size());
  w.Put(static_cast<std::uint64_t>(cells.size()));
  for (const CellEntry& c : cells) {
    w.Put(c.cell);
    w.Put(c.value);
    w.Put(c.visits);
    if (bakf) {
      const BakfState& b = *table.bakf(c.cell);
      w.Put(b.bias);
      w.Put(b.sq_error);
      w.Put(b.lambda);
      w.Put(b.nu);
    }
  }
  const std::string bytes = w.Finish();

  const std::string final_path = CheckpointPath(dir);
  const std::string tmp = final_path + ".tmp";
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) WriteFailed("cannot create", tmp);
  try {
    WriteWhole(fd, bytes, tmp);
    if (::fsync(fd) != 0) WriteFailed("cannot fsync", tmp);
  } catch (...) {
    ::close(fd);
    throw;
  }
  if (::close(fd) != 0) WriteFailed("cannot close", tmp);
  // Proven whole before it replaces the previous checkpoint.
  if (ReadAll(tmp) != bytes)
    throw CheckpointWriteError(fmt::format("{}: reads back different from what was written", tmp));
  if (::rename(tmp.c_str(), final_path.c_str()) != 0) WriteFailed("cannot rename", tmp);
  FsyncDir(dir);
}

std::optional<CheckpointState> ReadCheckpoint(const std::string& dir, const CheckpointState& expect,
                                              ValueTable& table) {
  const std::string path = CheckpointPath(dir);
  if (!std::filesystem::exists(path)) return std::nullopt;
  const std::string bytes = ReadAll(path);
  // Verify and compare before touching the table.
  const CheckpointState s = Parse(bytes, path, nullptr);
  if (s.run_id != expect.run_id)
    throw InputError(fmt::format("{}: checkpoint of run '{}', not of this run '{}'", path, s.run_id,
                                 expect.run_id));
  if (s.scenario_hash != expect.scenario_hash)
    throw InputError(path + ": checkpoint is for another scenario (hash differs)");
  if (s.mode != expect.mode)
    throw InputError(fmt::format("{}: checkpoint was written in {} mode", path, s.mode));
  if (nlohmann::json::parse(s.config_json) != nlohmann::json::parse(expect.config_json))
    throw InputError(path + ": checkpoint has other learner options or aggregation");
  Parse(bytes, path, &table);
  return s;
}

}  // namespace hhadp
