// SPDX-License-Identifier: MIT
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <type_traits>

#include "alloc/arena.hpp"
#include "alloc/assert.hpp"
#include "alloc/resource_stats.hpp"
#include "alloc/status.hpp"

namespace glossy::alloc {

/// A single-threaded FIFO ring whose capacity is fixed when its storage is attached: from an
/// arena (Init(arena, capacity)), from caller storage (Init(span)) or inline (InlineRing<T, N>).
/// It never touches the heap. The overflow vocabulary is SpscQueue's (OverflowPolicy): TryPush
/// refuses the new item when full, PushOverwrite discards the oldest; both count the item lost
/// in dropped(), and Stats() reports capacity, size, high-water and drops in items. Use
/// SpscQueue between threads; Ring inside one.
template <class T>
class Ring {
  static_assert(std::is_nothrow_default_constructible_v<T>);
  static_assert(std::is_nothrow_copy_assignable_v<T>);
  static_assert(std::is_trivially_destructible_v<T>, "slots live in arena memory");

 public:
  /// Creates a ring with no storage (capacity 0: every push is refused) until Init.
  Ring() noexcept = default;
  Ring(const Ring&) = delete;
  Ring& operator=(const Ring&) = delete;

  /// Bytes of arena storage Init takes for `capacity` items (for the memory plan).
  static constexpr std::size_t RequiredBytes(std::size_t capacity) noexcept {
    return capacity * sizeof(T) + alignof(T);
  }

  /// Takes storage for `capacity` (≥ 1) items from `arena`; call once, before any push.
  [[nodiscard]] Status Init(Arena& arena, std::size_t capacity) noexcept {
    GLOSSY_RETURN_IF_ERROR(CheckInit(capacity));
    Result<std::span<T>> slots = arena.AllocateArray<T>(capacity);
    if (!slots.ok()) return slots.status();
    slots_ = slots.value();
    return Status::Ok();
  }

  /// Uses `storage` (≥ 1 items, owned by the caller and outliving the ring); call once.
  [[nodiscard]] Status Init(std::span<T> storage) noexcept {
    GLOSSY_RETURN_IF_ERROR(CheckInit(storage.size()));
    slots_ = storage;
    return Status::Ok();
  }

  /// Appends `item`, or refuses it (counted in dropped()) when the ring is full.
  [[nodiscard]] bool TryPush(const T& item) noexcept {
    if (size_ == slots_.size()) {
      ++dropped_;
      return false;
    }
    Append(item);
    return true;
  }

  /// Appends `item`; when the ring is full the oldest item is discarded first (counted in
  /// dropped()). Returns false when an item was dropped. A ring without storage refuses.
  bool PushOverwrite(const T& item) noexcept {
    if (slots_.empty()) {
      ++dropped_;
      return false;
    }
    bool dropped = false;
    if (size_ == slots_.size()) {
      Advance();
      ++dropped_;
      dropped = true;
    }
    Append(item);
    return !dropped;
  }

  /// Moves the oldest item into `out`; false when the ring is empty.
  [[nodiscard]] bool TryPop(T& out) noexcept {
    if (size_ == 0) return false;
    out = slots_[head_];
    Advance();
    return true;
  }

  /// The oldest item; the ring must not be empty.
  [[nodiscard]] T& Front() noexcept {
    GLOSSY_ASSERT(size_ > 0, "Front on an empty ring");
    return slots_[head_];
  }
  [[nodiscard]] const T& Front() const noexcept {
    GLOSSY_ASSERT(size_ > 0, "Front on an empty ring");
    return slots_[head_];
  }
  /// Removes the oldest item; the ring must not be empty.
  void Pop() noexcept {
    GLOSSY_ASSERT(size_ > 0, "Pop on an empty ring");
    Advance();
  }
  /// Removes every item (capacity, high-water and drops are kept).
  void Clear() noexcept {
    head_ = 0;
    size_ = 0;
  }

  /// Items in the ring now.
  [[nodiscard]] std::size_t size() const noexcept { return size_; }
  /// Fixed capacity in items.
  [[nodiscard]] std::size_t capacity() const noexcept { return slots_.size(); }
  [[nodiscard]] bool empty() const noexcept { return size_ == 0; }
  [[nodiscard]] bool full() const noexcept { return size_ == slots_.size(); }
  /// Most items ever in the ring at once.
  [[nodiscard]] std::size_t high_water() const noexcept { return high_water_; }
  /// Items refused by TryPush plus items discarded by PushOverwrite.
  [[nodiscard]] std::uint64_t dropped() const noexcept { return dropped_; }
  /// Capacity, size, high-water (items) and drops, as SpscQueue::Stats.
  [[nodiscard]] ResourceStats Stats() const noexcept {
    return {slots_.size(), size_, high_water_, dropped_};
  }

 private:
  Status CheckInit(std::size_t capacity) const noexcept {
    if (!slots_.empty()) {
      return Status::Error(ErrorCode::kFailedPrecondition, "ring: storage attached twice");
    }
    if (capacity == 0) {
      return Status::Error(ErrorCode::kInvalidArgument, "ring: capacity must be at least 1");
    }
    return Status::Ok();
  }

  // Index of the slot `offset` places after the oldest (offset < capacity).
  std::size_t SlotAfterHead(std::size_t offset) const noexcept {
    const std::size_t i = head_ + offset;
    return i < slots_.size() ? i : i - slots_.size();
  }

  void Append(const T& item) noexcept {
    slots_[SlotAfterHead(size_)] = item;
    ++size_;
    if (size_ > high_water_) high_water_ = size_;
  }

  void Advance() noexcept {
    head_ = SlotAfterHead(1);
    --size_;
  }

  std::span<T> slots_;
  std::size_t head_ = 0;  // slot of the oldest item
  std::size_t size_ = 0;
  std::size_t high_water_ = 0;
  std::uint64_t dropped_ = 0;
};

/// A Ring whose N slots live inside the object (capacities that are compile-time constants).
template <class T, std::size_t N>
class InlineRing : public Ring<T> {
  static_assert(N > 0);

 public:
  InlineRing() noexcept {
    const Status s = this->Init(std::span<T>(storage_));
    GLOSSY_ASSERT(s.ok(), "InlineRing: %s", s.c_str());
  }

 private:
  T storage_[N] = {};
};

}  // namespace glossy::alloc
