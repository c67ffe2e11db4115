// SPDX-License-Identifier: MIT
#include "firmware_app/back_end_thread.hpp"

#include <system_error>

namespace glossy::firmware_app {

Status BackEndThread::Start(Work& work, bool threaded) {
  if (work_ != nullptr) {
    return Status::Error(ErrorCode::kFailedPrecondition, "back-end thread: Start called twice");
  }
  work_ = &work;
  threaded_ = threaded;
  if (!threaded) return Status::Ok();
  try {
    thread_ = std::thread([this] { Loop(); });
  } catch (const std::system_error& e) {
    return Status::Error(ErrorCode::kUnavailable, "back-end thread: cannot start: %s", e.what());
  }
  return Status::Ok();
}

void BackEndThread::Post() noexcept {
  if (work_ == nullptr) return;
  const std::uint64_t n = posted_.fetch_add(1, std::memory_order_acq_rel) + 1;
  if (!threaded_) {
    work_->RunDue();
    done_.store(n, std::memory_order_release);
    return;
  }
  { const std::lock_guard<std::mutex> lock(mutex_); }
  to_worker_.notify_one();
}

void BackEndThread::WaitIdle() noexcept {
  if (!threaded_ || !thread_.joinable()) return;
  const std::uint64_t want = posted_.load(std::memory_order_acquire);
  std::unique_lock<std::mutex> lock(mutex_);
  to_poster_.wait(lock, [&] {
    return done_.load(std::memory_order_acquire) >= want || stop_.load(std::memory_order_acquire);
  });
}

void BackEndThread::Loop() noexcept {
  for (;;) {
    std::uint64_t seen = 0;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      to_worker_.wait(lock, [&] {
        return stop_.load(std::memory_order_acquire) ||
               posted_.load(std::memory_order_acquire) != done_.load(std::memory_order_relaxed);
      });
      if (stop_.load(std::memory_order_acquire)) break;
      seen = posted_.load(std::memory_order_acquire);
    }
    work_->RunDue();
    done_.store(seen, std::memory_order_release);
    { const std::lock_guard<std::mutex> lock(mutex_); }
    to_poster_.notify_all();
  }
  { const std::lock_guard<std::mutex> lock(mutex_); }
  to_poster_.notify_all();
}

void BackEndThread::Stop() noexcept {
  stop_.store(true, std::memory_order_release);
  { const std::lock_guard<std::mutex> lock(mutex_); }
  to_worker_.notify_all();
  to_poster_.notify_all();
  if (thread_.joinable()) thread_.join();
}

}  // namespace glossy::firmware_app
