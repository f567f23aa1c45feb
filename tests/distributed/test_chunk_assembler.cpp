// The worker's assembly of table chunks (trainer/distributed/table_sync.h ChunkAssembler).
#include <gtest/gtest.h>

#include "trainer/distributed/table_sync.h"

namespace hhadp {
namespace {

wire::TableChunk Chunk(bool snapshot, std::uint64_t from, std::uint64_t to, std::uint32_t index,
                       std::uint32_t count, std::size_t entries = 3) {
  wire::TableChunk c;
  c.snapshot = snapshot;
  c.from_version = from;
  c.to_version = to;
  c.chunk_index = index;
  c.chunk_count = count;
  for (std::size_t i = 0; i < entries; ++i) {
    c.cells.push_back(index * 10 + i);
    c.values.push_back(1.0);
    c.visits.push_back(1);
  }
  return c;
}

TEST(ChunkAssembler, AnUpdateCompletesOnceEveryIndexHasCome) {
  ChunkAssembler a;
  EXPECT_FALSE(a.Add(Chunk(false, 4, 9, 0, 3), 1000));
  EXPECT_FALSE(a.Add(Chunk(false, 4, 9, 2, 3), 1000));
  const auto u = a.Add(Chunk(false, 4, 9, 1, 3), 1000);
  ASSERT_TRUE(u);
  EXPECT_EQ(u->from_version, 4u);
  EXPECT_EQ(u->to_version, 9u);
  ASSERT_EQ(u->chunks.size(), 3u);
  for (std::uint32_t i = 0; i < 3; ++i) EXPECT_EQ(u->chunks[i].chunk_index, i);
  EXPECT_EQ(a.assemblies(), 0u);
  EXPECT_EQ(a.entries(), 0u);
}

TEST(ChunkAssembler, ARedeliveredChunkCannotCompleteAnUpdateWithAHole) {
  ChunkAssembler a;
  EXPECT_FALSE(a.Add(Chunk(true, 0, 5, 0, 3), 1000));
  EXPECT_FALSE(a.Add(Chunk(true, 0, 5, 0, 3), 1000));
  EXPECT_FALSE(a.Add(Chunk(true, 0, 5, 2, 3), 1000));
  EXPECT_FALSE(a.Add(Chunk(true, 0, 5, 2, 3), 1000));
  EXPECT_TRUE(a.Add(Chunk(true, 0, 5, 1, 3), 1000));
}

TEST(ChunkAssembler, MalformedChunksAreDropped) {
  ChunkAssembler a;
  wire::TableChunk c = Chunk(false, 1, 2, 0, 1);
  c.values.pop_back();
  EXPECT_FALSE(a.Add(std::move(c), 1000));
  EXPECT_FALSE(a.Add(Chunk(false, 1, 2, 5, 3), 1000));         // index past the count
  EXPECT_FALSE(a.Add(Chunk(false, 1, 2, 0, 0), 1000));         // no chunks
  EXPECT_FALSE(a.Add(Chunk(false, 3, 2, 0, 1), 1000));         // delta backwards
  EXPECT_FALSE(a.Add(Chunk(false, 1, 2, 1, 2), 10));           // cells 10..12 of a 10-cell table
  EXPECT_FALSE(a.Add(Chunk(false, 1, 2, 0, 1u << 30), 1000));  // absurd count
  EXPECT_EQ(a.assemblies(), 0u);
  EXPECT_EQ(a.dropped(), 6u);
}

// A flood of chunks of updates that never complete holds at most the table's size in
// entries; what goes is the update furthest in the future, so the real one survives.
TEST(ChunkAssembler, AFloodHoldsNoMoreThanTheTable) {
  ChunkAssembler a;
  const std::uint64_t cells = 4000;                            // 2 full chunks
  EXPECT_FALSE(a.Add(Chunk(true, 0, 10, 0, 2, 2000), cells));  // the real snapshot, half
  for (std::uint32_t i = 0; i < 10000; ++i) {
    a.Add(Chunk(true, 0, 1'000'000 + i, i % 1000, 1000, 2000), cells);
    ASSERT_LE(a.entries(), cells);
    ASSERT_LE(a.assemblies(), 64u);
  }
  // The real snapshot is still there and completes.
  EXPECT_TRUE(a.Add(Chunk(true, 0, 10, 1, 2, 2000), cells));
}

TEST(ChunkAssembler, UselessAssembliesAreDroppedWhenTheReplicaMovesOn) {
  ChunkAssembler a;
  a.Add(Chunk(false, 2, 3, 0, 2), 1000);
  a.Add(Chunk(false, 8, 9, 0, 2), 1000);
  a.Add(Chunk(true, 0, 4, 0, 2), 1000);
  a.DropUseless(5, true);
  EXPECT_EQ(a.assemblies(), 1u);  // only the delta 8 -> 9 can still apply
}

}  // namespace
}  // namespace hhadp
