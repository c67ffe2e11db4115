// SPDX-License-Identifier: MIT
// alloc/ benchmarks: SpscQueue push+pop throughput between two threads, Arena and Pool cost.
#include <benchmark/benchmark.h>

#include <array>
#include <atomic>
#include <cstdint>
#include <thread>
#include <vector>

#include "alloc/arena.hpp"
#include "alloc/pool.hpp"
#include "alloc/spsc_queue.hpp"

namespace {

using glossy::alloc::Arena;
using glossy::alloc::Pool;
using glossy::alloc::SpscQueue;

// A sensor-sample-sized item (64 bytes).
struct Sample {
  std::uint64_t seq = 0;
  std::array<double, 7> payload{};
};

// Moves `items` samples from this thread to a consumer thread through a queue of the given
// capacity. Reports items/s over push plus pop.
void BM_SpscPushPop(benchmark::State& state) {
  const auto capacity = static_cast<std::size_t>(state.range(0));
  constexpr std::uint64_t kBatch = 1 << 16;
  std::vector<std::byte> region(SpscQueue<Sample>::RequiredBytes(capacity));
  Arena arena(region);
  SpscQueue<Sample> queue;
  if (!queue.Init(arena, capacity).ok()) {
    state.SkipWithError("queue init failed");
    return;
  }
  std::atomic<std::uint64_t> consumed{0};
  std::atomic<bool> stop{false};
  std::thread consumer([&] {
    Sample s;
    std::uint64_t n = 0;
    while (!stop.load(std::memory_order_relaxed)) {
      if (queue.TryPop(s)) consumed.store(++n, std::memory_order_release);
    }
  });
  std::uint64_t produced = 0;
  for (auto _ : state) {
    for (std::uint64_t i = 0; i < kBatch; ++i) {
      Sample s;
      s.seq = produced + 1;
      while (!queue.TryPush(s)) {
      }
      ++produced;
    }
    while (consumed.load(std::memory_order_acquire) != produced) {
    }
  }
  stop.store(true);
  consumer.join();
  state.SetItemsProcessed(static_cast<std::int64_t>(produced));
  state.counters["dropped"] = static_cast<double>(queue.dropped());
}
BENCHMARK(BM_SpscPushPop)->Name("alloc/spsc_push_pop")->Arg(64)->Arg(1024)->UseRealTime();

// Same, with the latest-wins policy: the producer never waits, drops are counted.
void BM_SpscPushOverwrite(benchmark::State& state) {
  const auto capacity = static_cast<std::size_t>(state.range(0));
  constexpr std::uint64_t kBatch = 1 << 16;
  std::vector<std::byte> region(SpscQueue<Sample>::RequiredBytes(capacity));
  Arena arena(region);
  SpscQueue<Sample> queue;
  if (!queue.Init(arena, capacity).ok()) {
    state.SkipWithError("queue init failed");
    return;
  }
  std::atomic<bool> stop{false};
  std::thread consumer([&] {
    Sample s;
    while (!stop.load(std::memory_order_relaxed)) benchmark::DoNotOptimize(queue.TryPop(s));
  });
  std::uint64_t produced = 0;
  for (auto _ : state) {
    for (std::uint64_t i = 0; i < kBatch; ++i) {
      Sample s;
      s.seq = ++produced;
      queue.PushOverwrite(s);
    }
  }
  stop.store(true);
  consumer.join();
  state.SetItemsProcessed(static_cast<std::int64_t>(produced));
  state.counters["drop_fraction"] =
      static_cast<double>(queue.dropped()) / static_cast<double>(produced);
}
BENCHMARK(BM_SpscPushOverwrite)->Name("alloc/spsc_push_overwrite")->Arg(64)->UseRealTime();

// One 64-byte aligned allocation; the arena is rewound when full (outside the count).
void BM_ArenaAllocate(benchmark::State& state) {
  const auto bytes = static_cast<std::size_t>(state.range(0));
  std::vector<std::byte> region(1 << 20);
  Arena arena(region);
  for (auto _ : state) {
    auto r = arena.Allocate(bytes, 16);
    if (!r.ok()) {
      arena.Reset();
      r = arena.Allocate(bytes, 16);
    }
    benchmark::DoNotOptimize(r.value());
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_ArenaAllocate)->Name("alloc/arena_allocate")->Arg(16)->Arg(256);

// Mark, three allocations, rewind: a scratch-space cycle.
void BM_ArenaMarkRewind(benchmark::State& state) {
  std::vector<std::byte> region(1 << 16);
  Arena arena(region);
  for (auto _ : state) {
    const Arena::Mark m = arena.GetMark();
    benchmark::DoNotOptimize(arena.Allocate(64, 64).value());
    benchmark::DoNotOptimize(arena.Allocate(1000, 8).value());
    benchmark::DoNotOptimize(arena.Allocate(12, 4).value());
    benchmark::DoNotOptimize(arena.Rewind(m).ok());
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_ArenaMarkRewind)->Name("alloc/arena_mark_rewind");

// Pool acquire + release of a 64-byte object; new/delete of the same for comparison.
void BM_PoolAcquireRelease(benchmark::State& state) {
  std::vector<std::byte> region(1 << 16);
  Arena arena(region);
  Pool<Sample> pool;
  if (!pool.Init(arena, 256).ok()) {
    state.SkipWithError("pool init failed");
    return;
  }
  for (auto _ : state) {
    Sample* s = pool.Acquire();
    benchmark::DoNotOptimize(s);
    benchmark::DoNotOptimize(pool.Release(s).ok());
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_PoolAcquireRelease)->Name("alloc/pool_acquire_release");

void BM_HeapNewDelete(benchmark::State& state) {
  for (auto _ : state) {
    auto* s = new Sample();
    benchmark::DoNotOptimize(s);
    delete s;
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_HeapNewDelete)->Name("alloc/heap_new_delete");

}  // namespace
