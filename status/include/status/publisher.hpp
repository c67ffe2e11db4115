// SPDX-License-Identifier: MIT
#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <cstring>
#include <type_traits>

namespace glossy::status {

/// Hands a value of T from one writer thread to any number of reader threads (a sequence lock).
/// Publish never blocks and never waits for readers; a reader copies the value and retries when
/// a publish overlapped its copy, so it never sees a torn value. The value is held as atomic words
/// (release stores, acquire loads: plain moves on x86), so no access is a data race
/// (ThreadSanitizer-clean), and the object needs no heap: it is its own storage. One writer at a
/// time (each end of the mission has its own).
template <class T>
class Publisher {
  static_assert(std::is_trivially_copyable_v<T>, "published values are copied word by word");

 public:
  Publisher() = default;
  Publisher(const Publisher&) = delete;
  Publisher& operator=(const Publisher&) = delete;

  /// Makes `value` the published value. Wait-free for the writer.
  void Publish(const T& value) noexcept {
    // Word by word straight from `value` (no copy on the stack: values are up to tens of KiB
    // and readers run on threads with small stacks).
    const auto* bytes = reinterpret_cast<const unsigned char*>(&value);
    const std::uint64_t s = sequence_.load(std::memory_order_relaxed);
    sequence_.store(s + 1, std::memory_order_relaxed);  // odd: a publish is under way
    // Release stores of the words (no standalone fence: GCC's ThreadSanitizer has none): a reader
    // whose acquire load sees a new word also sees the odd sequence stored before it.
    for (std::size_t i = 0; i < kWords; ++i) {
      std::uint64_t w = 0;
      std::memcpy(&w, bytes + i * sizeof w, WordBytes(i));
      words_[i].store(w, std::memory_order_release);
    }
    sequence_.store(s + 2, std::memory_order_release);
    publishes_.fetch_add(1, std::memory_order_relaxed);
  }

  /// Copies the published value into `out` when one consistent copy is had within
  /// `max_attempts` tries (a try fails only when a publish overlapped it); returns false
  /// otherwise, with `out` holding a partial copy (do not use it), or when nothing was
  /// published yet (then `out` is unchanged).
  [[nodiscard]] bool TryRead(T& out, int max_attempts = 1000) const noexcept {
    auto* bytes = reinterpret_cast<unsigned char*>(&out);
    for (int attempt = 0; attempt < max_attempts; ++attempt) {
      const std::uint64_t before = sequence_.load(std::memory_order_acquire);
      if (before == 0) return false;
      if ((before & 1) == 0) {
        // Acquire loads: the second sequence load cannot move before them, and one that reads a
        // newer publish's word makes that publish's odd sequence visible to it.
        for (std::size_t i = 0; i < kWords; ++i) {
          const std::uint64_t w = words_[i].load(std::memory_order_acquire);
          std::memcpy(bytes + i * sizeof w, &w, WordBytes(i));
        }
        if (sequence_.load(std::memory_order_relaxed) == before) return true;
      }
      retries_.fetch_add(1, std::memory_order_relaxed);
    }
    return false;
  }

  /// Publishes so far.
  [[nodiscard]] std::uint64_t publishes() const noexcept {
    return publishes_.load(std::memory_order_relaxed);
  }
  /// Read attempts that overlapped a publish and were retried (contention, not loss).
  [[nodiscard]] std::uint64_t read_retries() const noexcept {
    return retries_.load(std::memory_order_relaxed);
  }

 private:
  static constexpr std::size_t kWords =
      (sizeof(T) + sizeof(std::uint64_t) - 1) / sizeof(std::uint64_t);
  // Bytes of T in word i (the last word may be partial).
  static constexpr std::size_t WordBytes(std::size_t i) noexcept {
    return i + 1 < kWords ? sizeof(std::uint64_t) : sizeof(T) - i * sizeof(std::uint64_t);
  }

  std::atomic<std::uint64_t> sequence_{0};
  std::array<std::atomic<std::uint64_t>, kWords> words_{};
  std::atomic<std::uint64_t> publishes_{0};
  mutable std::atomic<std::uint64_t> retries_{0};
};

}  // namespace glossy::status
