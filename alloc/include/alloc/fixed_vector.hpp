// SPDX-License-Identifier: MIT
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <type_traits>

#include "alloc/arena.hpp"
#include "alloc/assert.hpp"
#include "alloc/status.hpp"

namespace glossy::alloc {

/// A vector with a capacity fixed when its storage is attached: from an arena (Init) or inline
/// (InlineVector<T, N>). Functions take `FixedVector<T>&` whatever the capacity, as ETL's
/// ivector does, so signatures never carry a size. Growth past capacity is refused and counted,
/// never reallocates. T must be trivially destructible (arena memory is never destroyed).
template <class T>
class FixedVector {
  static_assert(std::is_trivially_destructible_v<T>);

 public:
  using value_type = T;
  using iterator = T*;
  using const_iterator = const T*;

  /// Creates a vector with no storage (capacity 0) until Init.
  FixedVector() noexcept = default;
  FixedVector(const FixedVector&) = delete;
  FixedVector& operator=(const FixedVector&) = delete;

  /// Takes storage for `capacity` elements from `arena`; call once.
  [[nodiscard]] Status Init(Arena& arena, std::size_t capacity) noexcept {
    if (data_ != nullptr) {
      return Status::Error(ErrorCode::kFailedPrecondition, "vector: storage attached twice");
    }
    if (capacity > SIZE_MAX / sizeof(T)) {
      return Status::Error(ErrorCode::kOutOfMemory, "vector: capacity %zu overflows", capacity);
    }
    Result<void*> raw = arena.Allocate(capacity * sizeof(T), alignof(T));
    if (!raw.ok()) return raw.status();
    data_ = static_cast<T*>(raw.value());
    capacity_ = capacity;
    size_ = 0;
    return Status::Ok();
  }

  /// Appends `value`; false (counted) when full.
  [[nodiscard]] bool PushBack(const T& value) noexcept {
    if (size_ == capacity_) {
      ++overflows_;
      return false;
    }
    new (data_ + size_) T(value);
    ++size_;
    if (size_ > high_water_) high_water_ = size_;
    return true;
  }
  /// Removes the last element; the vector must not be empty.
  void PopBack() noexcept {
    GLOSSY_ASSERT(size_ > 0, "PopBack on an empty vector");
    --size_;
  }
  /// Sets the size to `n` (≤ capacity), value-initialising new elements; false when too large.
  [[nodiscard]] bool Resize(std::size_t n) noexcept {
    if (n > capacity_) {
      ++overflows_;
      return false;
    }
    for (std::size_t i = size_; i < n; ++i) new (data_ + i) T();
    size_ = n;
    if (size_ > high_water_) high_water_ = size_;
    return true;
  }
  /// Removes every element (capacity is kept).
  void Clear() noexcept { size_ = 0; }

  T& operator[](std::size_t i) noexcept {
    GLOSSY_ASSERT(i < size_, "index %zu out of range (size %zu)", i, size_);
    return data_[i];
  }
  const T& operator[](std::size_t i) const noexcept {
    GLOSSY_ASSERT(i < size_, "index %zu out of range (size %zu)", i, size_);
    return data_[i];
  }
  T& back() noexcept { return (*this)[size_ - 1]; }

  T* begin() noexcept { return data_; }
  T* end() noexcept { return data_ + size_; }
  const T* begin() const noexcept { return data_; }
  const T* end() const noexcept { return data_ + size_; }
  T* data() noexcept { return data_; }
  const T* data() const noexcept { return data_; }

  /// The elements as a span (a capacity-free view).
  std::span<T> span() noexcept { return {data_, size_}; }
  std::span<const T> span() const noexcept { return {data_, size_}; }

  [[nodiscard]] std::size_t size() const noexcept { return size_; }
  [[nodiscard]] std::size_t capacity() const noexcept { return capacity_; }
  [[nodiscard]] bool empty() const noexcept { return size_ == 0; }
  [[nodiscard]] bool full() const noexcept { return size_ == capacity_; }
  /// Capacity, size, high-water (elements) and refused growth.
  [[nodiscard]] ResourceStats Stats() const noexcept {
    return {capacity_, size_, high_water_, overflows_};
  }

 protected:
  void AttachInline(T* storage, std::size_t capacity) noexcept {
    data_ = storage;
    capacity_ = capacity;
  }

 private:
  T* data_ = nullptr;
  std::size_t capacity_ = 0;
  std::size_t size_ = 0;
  std::size_t high_water_ = 0;
  std::uint64_t overflows_ = 0;
};

/// A FixedVector whose N elements of storage live inside the object (for small scratch sets).
template <class T, std::size_t N>
class InlineVector : public FixedVector<T> {
 public:
  InlineVector() noexcept { this->AttachInline(reinterpret_cast<T*>(storage_), N); }

 private:
  alignas(T) unsigned char storage_[N * sizeof(T)];
};

}  // namespace glossy::alloc
