// SPDX-License-Identifier: MIT
#pragma once

#include <atomic>
#include <bit>
#include <cstddef>
#include <cstdint>
#include <span>
#include <thread>
#include <type_traits>

#include "alloc/arena.hpp"
#include "alloc/resource_stats.hpp"
#include "alloc/status.hpp"

namespace glossy::alloc {

/// How a producer treats a full queue.
enum class OverflowPolicy : std::uint8_t {
  kRejectNew,   ///< TryPush: the new item is refused and counted (commands, submaps).
  kDropOldest,  ///< PushOverwrite: the oldest item is discarded and counted (sensor streams).
};

/// A lock-free single-producer single-consumer ring whose capacity is fixed at Init and whose
/// storage comes from an arena. Each slot carries a sequence number (Vyukov's bounded-queue
/// scheme, doubled so that a capacity of 1 works: 2p means free for item p, 2p + 1 holds
/// item p), which lets the producer drop the oldest item without racing the consumer: both
/// claim the oldest slot with one compare-and-swap on the read position, and whoever wins owns
/// it. Every dropped or refused item is counted.
///
/// TryPush and TryPop never wait. PushOverwrite waits only in one case: the queue is full and
/// the consumer has claimed the oldest slot but not finished copying it out. The producer spins
/// briefly, then yields the processor until the copy is done; if the consumer thread is
/// preempted mid-copy the producer waits for it (give the consumer a priority no lower than
/// the producer's).
template <class T>
class SpscQueue {
  static_assert(std::is_nothrow_default_constructible_v<T>);
  static_assert(std::is_nothrow_copy_assignable_v<T>);
  static_assert(std::is_trivially_destructible_v<T>, "slots live in arena memory");

 public:
  SpscQueue() noexcept = default;
  SpscQueue(const SpscQueue&) = delete;
  SpscQueue& operator=(const SpscQueue&) = delete;

  /// Bytes of arena storage Init takes for `capacity` items (for the memory plan).
  static constexpr std::size_t RequiredBytes(std::size_t capacity) noexcept {
    return capacity * sizeof(Slot) + alignof(Slot);
  }

  /// Takes storage for `capacity` (≥ 1) items from `arena`; call once, before any push or pop.
  [[nodiscard]] Status Init(Arena& arena, std::size_t capacity) noexcept {
    if (!slots_.empty()) {
      return Status::Error(ErrorCode::kFailedPrecondition, "queue: Init called twice");
    }
    if (capacity == 0) {
      return Status::Error(ErrorCode::kInvalidArgument, "queue: capacity must be at least 1");
    }
    Result<std::span<Slot>> slots = arena.AllocateArray<Slot>(capacity);
    if (!slots.ok()) return slots.status();
    slots_ = slots.value();
    for (std::size_t i = 0; i < capacity; ++i)
      slots_[i].seq.store(Free(i), std::memory_order_relaxed);
    mask_ = std::has_single_bit(capacity) ? capacity - 1 : 0;
    return Status::Ok();
  }

  /// Producer: appends `item`, or refuses it (counted as dropped) when the queue is full.
  [[nodiscard]] bool TryPush(const T& item) noexcept {
    const std::uint64_t pos = head_.load(std::memory_order_relaxed);
    Slot& slot = SlotAt(pos);
    if (slot.seq.load(std::memory_order_acquire) != Free(pos)) {
      CountDrop();
      return false;
    }
    Publish(slot, pos, item);
    return true;
  }

  /// Producer: appends `item`; when the queue is full the oldest item is discarded (counted).
  /// Returns false when an item was dropped.
  bool PushOverwrite(const T& item) noexcept {
    const std::uint64_t pos = head_.load(std::memory_order_relaxed);
    Slot& slot = SlotAt(pos);
    bool dropped = false;
    if (slot.seq.load(std::memory_order_acquire) != Free(pos)) {
      // Full: the slot still holds item pos - capacity. Claim it the way the consumer would.
      std::uint64_t oldest = pos - slots_.size();
      if (tail_.compare_exchange_strong(oldest, oldest + 1, std::memory_order_acq_rel,
                                        std::memory_order_acquire)) {
        CountDrop();
        dropped = true;
      } else {
        // The consumer claimed it first and is copying it out; wait for the release.
        for (int spins = 0; slot.seq.load(std::memory_order_acquire) != Free(pos); ++spins) {
          if (spins < kSpinsBeforeYield) {
            Relax();
          } else {
            std::this_thread::yield();
          }
        }
      }
    }
    Publish(slot, pos, item);
    return !dropped;
  }

  /// Consumer: moves the oldest item into `out`; false when the queue is empty.
  [[nodiscard]] bool TryPop(T& out) noexcept {
    std::uint64_t pos = tail_.load(std::memory_order_acquire);
    for (;;) {
      Slot& slot = SlotAt(pos);
      const std::uint64_t seq = slot.seq.load(std::memory_order_acquire);
      if (seq != Holding(pos)) {
        if (seq < Holding(pos)) return false;  // empty (or the item is still being written)
        // The producer dropped item pos and reused its slot: start again from the new oldest.
        pos = tail_.load(std::memory_order_acquire);
        continue;
      }
      if (tail_.compare_exchange_weak(pos, pos + 1, std::memory_order_acq_rel,
                                      std::memory_order_acquire)) {
        out = slot.value;
        slot.seq.store(Free(pos + slots_.size()), std::memory_order_release);
        return true;
      }
      // The producer dropped this item meanwhile; `pos` now holds the new read position.
    }
  }

  /// Items in the queue now (exact when called by the producer or consumer between operations).
  [[nodiscard]] std::size_t size() const noexcept {
    const std::uint64_t tail = tail_.load(std::memory_order_acquire);
    const std::uint64_t head = head_.load(std::memory_order_acquire);
    const std::uint64_t n = head > tail ? head - tail : 0;
    return static_cast<std::size_t>(n < slots_.size() ? n : slots_.size());
  }
  /// Fixed capacity in items.
  [[nodiscard]] std::size_t capacity() const noexcept { return slots_.size(); }
  /// Most items ever in the queue at once (as seen by the producer after a push).
  [[nodiscard]] std::size_t high_water() const noexcept {
    return static_cast<std::size_t>(high_water_.load(std::memory_order_relaxed));
  }
  /// Items refused by TryPush plus items discarded by PushOverwrite.
  [[nodiscard]] std::uint64_t dropped() const noexcept {
    return dropped_.load(std::memory_order_relaxed);
  }
  /// Capacity, size, high-water (items) and drops.
  [[nodiscard]] ResourceStats Stats() const noexcept {
    return {slots_.size(), size(), high_water(), dropped()};
  }

 private:
  struct Slot {
    std::atomic<std::uint64_t> seq{0};
    T value{};
  };

  // Slot sequence values: free for writing item `pos`, or holding item `pos`.
  static constexpr std::uint64_t Free(std::uint64_t pos) noexcept { return 2 * pos; }
  static constexpr std::uint64_t Holding(std::uint64_t pos) noexcept { return 2 * pos + 1; }

  Slot& SlotAt(std::uint64_t pos) noexcept {
    const std::size_t index = mask_ != 0 ? static_cast<std::size_t>(pos & mask_)
                                         : static_cast<std::size_t>(pos % slots_.size());
    return slots_[index];
  }

  void Publish(Slot& slot, std::uint64_t pos, const T& item) noexcept {
    slot.value = item;
    slot.seq.store(Holding(pos), std::memory_order_release);
    head_.store(pos + 1, std::memory_order_release);
    // High-water without reading the consumer's cache line on every push: the size computed
    // from a stale read position can only be too large, so the position is re-read only when
    // that estimate would raise the mark.
    const std::uint64_t mark = high_water_.load(std::memory_order_relaxed);
    if (pos + 1 - cached_tail_ > mark) {
      cached_tail_ = tail_.load(std::memory_order_relaxed);
      const std::uint64_t size = pos + 1 - cached_tail_;
      if (size > mark) high_water_.store(size, std::memory_order_relaxed);
    }
  }

  // Only the producer writes the drop counter, so a load-add-store is exact.
  void CountDrop() noexcept {
    dropped_.store(dropped_.load(std::memory_order_relaxed) + 1, std::memory_order_relaxed);
  }

  static constexpr int kSpinsBeforeYield = 64;

  static void Relax() noexcept {
#if defined(__x86_64__) || defined(__i386__)
    __builtin_ia32_pause();
#else
    std::this_thread::yield();
#endif
  }

  std::span<Slot> slots_;
  std::size_t mask_ = 0;
  alignas(64) std::atomic<std::uint64_t> head_{0};  // written by the producer only
  std::uint64_t cached_tail_ = 0;                   // producer's last read of tail_
  alignas(64) std::atomic<std::uint64_t> tail_{0};  // claimed by CAS (consumer; producer on drop)
  alignas(64) std::atomic<std::uint64_t> high_water_{0};
  std::atomic<std::uint64_t> dropped_{0};
};

}  // namespace glossy::alloc
