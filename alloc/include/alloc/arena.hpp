// SPDX-License-Identifier: MIT
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <type_traits>

#include "alloc/resource_stats.hpp"
#include "alloc/status.hpp"

namespace glossy::alloc {

/// A monotonic bump allocator over a caller-owned region. Allocation is O(1), never touches the
/// heap, and fails with an error value when the region is exhausted. Memory is given back only
/// all at once, by Rewind to a Mark or Reset. Not thread-safe: one owner at a time.
class Arena {
 public:
  /// A position in the arena to rewind to.
  struct Mark {
    std::size_t offset = 0;
  };

  /// Creates an empty arena with no region (every allocation fails until Init).
  Arena() noexcept = default;
  /// Creates an arena over `region`; the arena does not own it.
  explicit Arena(std::span<std::byte> region) noexcept { Init(region); }
  Arena(const Arena&) = delete;
  Arena& operator=(const Arena&) = delete;

  /// Points the arena at `region` and forgets all previous allocations and statistics.
  void Init(std::span<std::byte> region) noexcept;

  /// Returns `bytes` bytes aligned to `align` (a power of two), or an error on exhaustion or a
  /// bad alignment. Zero bytes gives a valid, unique-enough aligned pointer.
  [[nodiscard]] Result<void*> Allocate(std::size_t bytes, std::size_t align) noexcept {
    const auto base = reinterpret_cast<std::uintptr_t>(region_.data());
    const std::uintptr_t cursor = base + used_;
    const std::uintptr_t aligned = (cursor + (align - 1)) & ~(std::uintptr_t{align} - 1);
    const std::size_t padding = aligned - cursor;
    const std::size_t available = region_.size() - used_;
    // One test covers a bad alignment (not a power of two), wrap-around and exhaustion.
    if ((align & (align - 1)) != 0 || align == 0 || aligned < cursor || padding > available ||
        bytes > available - padding) [[unlikely]] {
      return Refuse(bytes, align);
    }
    used_ += padding + bytes;
    if (used_ > high_water_) high_water_ = used_;
    return reinterpret_cast<void*>(aligned);
  }

  /// Returns `count` value-initialised T. T must be trivially destructible: arenas never run
  /// destructors.
  template <class T>
  [[nodiscard]] Result<std::span<T>> AllocateArray(std::size_t count) noexcept {
    static_assert(std::is_trivially_destructible_v<T>, "arena memory is never destroyed");
    static_assert(std::is_default_constructible_v<T>);
    if (count > SIZE_MAX / sizeof(T)) {
      ++failures_;
      return Status::Error(ErrorCode::kOutOfMemory, "arena: %zu elements of %zu bytes overflow",
                           count, sizeof(T));
    }
    Result<void*> raw = Allocate(count * sizeof(T), alignof(T));
    if (!raw.ok()) return raw.status();
    T* first = static_cast<T*>(raw.value());
    for (std::size_t i = 0; i < count; ++i) new (first + i) T();
    return std::span<T>(first, count);
  }

  /// AllocateArray into `out` (left unchanged on failure), for initialisers that take many.
  template <class T>
  [[nodiscard]] Status AllocateInto(std::span<T>& out, std::size_t count) noexcept {
    Result<std::span<T>> r = AllocateArray<T>(count);
    if (!r.ok()) return r.status();
    out = r.value();
    return Status::Ok();
  }

  /// Returns the current position.
  [[nodiscard]] Mark GetMark() const noexcept { return Mark{used_}; }
  /// Frees everything allocated after `mark`; errors if `mark` lies beyond the current position.
  [[nodiscard]] Status Rewind(Mark mark) noexcept;
  /// Frees everything (the high-water mark is kept).
  void Reset() noexcept { used_ = 0; }

  /// Bytes handed out (including alignment padding).
  [[nodiscard]] std::size_t used() const noexcept { return used_; }
  /// Size of the region in bytes.
  [[nodiscard]] std::size_t capacity() const noexcept { return region_.size(); }
  /// Most bytes ever in use at once.
  [[nodiscard]] std::size_t high_water() const noexcept { return high_water_; }
  /// Number of allocations refused.
  [[nodiscard]] std::uint64_t failures() const noexcept { return failures_; }
  /// Capacity, use, high-water (bytes) and refused allocations.
  [[nodiscard]] ResourceStats Stats() const noexcept {
    return {region_.size(), used_, high_water_, failures_};
  }
  /// True when `p` points into this arena's region.
  [[nodiscard]] bool Owns(const void* p) const noexcept;

 private:
  // Counts a refused allocation and says why.
  Status Refuse(std::size_t bytes, std::size_t align) noexcept;

  std::span<std::byte> region_;
  std::size_t used_ = 0;
  std::size_t high_water_ = 0;
  std::uint64_t failures_ = 0;
};

}  // namespace glossy::alloc
