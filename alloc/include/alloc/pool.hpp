// SPDX-License-Identifier: MIT
#pragma once

#include <cstddef>
#include <cstdint>
#include <new>
#include <span>
#include <utility>

#include "alloc/arena.hpp"
#include "alloc/resource_stats.hpp"
#include "alloc/status.hpp"

namespace glossy::alloc {

/// A fixed number of T-sized blocks taken from an arena once, handed out and returned in O(1)
/// through an intrusive free list. Acquire constructs a T in place, Release destroys it. A
/// release of a pointer the pool did not hand out (or already took back) is refused with an
/// error, never corrupts the list. Not thread-safe.
template <class T>
class Pool {
 public:
  Pool() noexcept = default;
  Pool(const Pool&) = delete;
  Pool& operator=(const Pool&) = delete;
  ~Pool() {
    for (std::size_t i = 0; i < blocks_.size(); ++i) {
      if (in_use_[i]) blocks_[i].Object()->~T();
    }
  }

  /// Takes storage for `capacity` blocks from `arena`; call once.
  [[nodiscard]] Status Init(Arena& arena, std::size_t capacity) noexcept {
    if (!blocks_.empty()) {
      return Status::Error(ErrorCode::kFailedPrecondition, "pool: Init called twice");
    }
    if (capacity == 0 || capacity > kNone) {
      return Status::Error(ErrorCode::kInvalidArgument, "pool: capacity %zu out of range",
                           capacity);
    }
    Result<std::span<Block>> blocks = arena.AllocateArray<Block>(capacity);
    if (!blocks.ok()) return blocks.status();
    Result<std::span<bool>> flags = arena.AllocateArray<bool>(capacity);
    if (!flags.ok()) return flags.status();
    blocks_ = blocks.value();
    in_use_ = flags.value();
    for (std::size_t i = 0; i < capacity; ++i) {
      blocks_[i].next = (i + 1 < capacity) ? static_cast<std::uint32_t>(i + 1) : kNone;
    }
    free_head_ = 0;
    return Status::Ok();
  }

  /// Constructs a T from `args` in a free block; returns nullptr (counted) when none is free.
  template <class... Args>
  [[nodiscard]] T* Acquire(Args&&... args) noexcept(std::is_nothrow_constructible_v<T, Args...>) {
    if (free_head_ == kNone) {
      ++exhausted_;
      return nullptr;
    }
    const std::uint32_t index = free_head_;
    Block& block = blocks_[index];
    const std::uint32_t next = block.next;
    // Construct first: if T's constructor throws, the block is still free.
    T* object = new (block.storage) T(std::forward<Args>(args)...);
    free_head_ = next;
    in_use_[index] = true;
    ++in_use_count_;
    if (in_use_count_ > high_water_) high_water_ = in_use_count_;
    return object;
  }

  /// Destroys `object` and returns its block to the free list.
  [[nodiscard]] Status Release(T* object) noexcept {
    const std::size_t index = IndexOf(object);
    if (index == kNotOurs || !in_use_[index]) {
      return Status::Error(ErrorCode::kInvalidArgument,
                           "pool: release of %p, which this pool does not have out",
                           static_cast<const void*>(object));
    }
    object->~T();
    in_use_[index] = false;
    --in_use_count_;
    blocks_[index].next = free_head_;
    free_head_ = static_cast<std::uint32_t>(index);
    return Status::Ok();
  }

  /// Number of blocks.
  [[nodiscard]] std::size_t capacity() const noexcept { return blocks_.size(); }
  /// Blocks handed out now.
  [[nodiscard]] std::size_t in_use() const noexcept { return in_use_count_; }
  /// Most blocks ever out at once.
  [[nodiscard]] std::size_t high_water() const noexcept { return high_water_; }
  /// Acquire calls refused because every block was out.
  [[nodiscard]] std::uint64_t exhausted() const noexcept { return exhausted_; }
  /// Capacity, use, high-water (blocks) and refused acquisitions.
  [[nodiscard]] ResourceStats Stats() const noexcept {
    return {blocks_.size(), in_use_count_, high_water_, exhausted_};
  }

 private:
  static constexpr std::uint32_t kNone = UINT32_MAX;
  static constexpr std::size_t kNotOurs = SIZE_MAX;

  union Block {
    Block() noexcept : next(kNone) {}
    T* Object() noexcept { return std::launder(reinterpret_cast<T*>(storage)); }
    std::uint32_t next;
    alignas(T) unsigned char storage[sizeof(T)];
  };
  static_assert(std::is_trivially_destructible_v<Block>);

  std::size_t IndexOf(const T* object) const noexcept {
    if (blocks_.empty()) return kNotOurs;
    const auto p = reinterpret_cast<std::uintptr_t>(object);
    const auto base = reinterpret_cast<std::uintptr_t>(blocks_.data());
    if (p < base) return kNotOurs;
    const std::uintptr_t offset = p - base;
    if (offset % sizeof(Block) != 0) return kNotOurs;
    const std::size_t index = offset / sizeof(Block);
    return index < blocks_.size() ? index : kNotOurs;
  }

  std::span<Block> blocks_;
  std::span<bool> in_use_;
  std::uint32_t free_head_ = kNone;
  std::size_t in_use_count_ = 0;
  std::size_t high_water_ = 0;
  std::uint64_t exhausted_ = 0;
};

}  // namespace glossy::alloc
