#pragma once
// The coordinator's checkpoint: everything a resumed run needs to reach the table an
// uninterrupted run would (docs/DISTRIBUTED.md "Checkpoints"). <dir>/checkpoint.bin is
//   "HHADPCK2", u64 header length, header (JSON), u64 cell count,
//   per visited cell: cell u64, value f64, visits u32 and, with BAKF, its 4 f64,
//   SHA-256 of every byte before it.
// A new checkpoint is written to checkpoint.bin.tmp, every write and fsync checked,
// read back and verified, and only then renamed over the previous one (and the
// directory fsync'ed): a crash or a full disk never leaves less than the last whole
// checkpoint.
#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "trainer/learning/value_table.h"

namespace hhadp {

// What besides the table a checkpoint holds.
struct CheckpointState {
  std::string run_id;
  std::string scenario_hash;
  std::string config_json;  // the resolved training configuration (FieldsToJson)
  std::string mode;         // "sync" or "async"
  std::uint64_t table_version = 0;
  std::uint64_t next_path = 0;         // first path id not yet handed out
  std::vector<std::uint64_t> pending;  // handed out or queued, not applied: run again
  std::uint64_t paths_applied = 0;
  std::vector<double> objective_N2;  // per applied path
};

// A checkpoint could not be written (disk full, permissions): the run goes on and
// tries again later; the previous checkpoint is intact.
class CheckpointWriteError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Writes `state` and every visited cell of `table` (with its BAKF state, if kept).
// Throws CheckpointWriteError.
void WriteCheckpoint(const std::string& dir, const CheckpointState& state, const ValueTable& table);

// The checkpoint in `dir`, loaded into `table` (which must be empty and of the run's
// size), or nothing if there is none. Throws InputError, naming the file, for a torn,
// corrupt or foreign checkpoint: another run id, scenario, mode or configuration than
// `expect` (whose table_version, paths and objective are ignored).
std::optional<CheckpointState> ReadCheckpoint(const std::string& dir, const CheckpointState& expect,
                                              ValueTable& table);

std::string CheckpointPath(const std::string& dir);

}  // namespace hhadp
