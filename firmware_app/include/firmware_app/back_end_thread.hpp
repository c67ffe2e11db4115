// SPDX-License-Identifier: MIT
// glossyd's back-end thread (docs/runtime.md): the front end (the mission thread) posts work
// when a submap closes; this thread runs the back end for it while the front end goes on with
// the next scans. Lockstep waits for it after every post, so that a threaded lockstep mission
// is the single-threaded one; inline runs the work on the poster's thread.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <mutex>
#include <thread>

#include "alloc/status.hpp"

namespace glossy::firmware_app {

class BackEndThread {
 public:
  /// What the thread runs: everything due (every closed submap waiting, the first plan), then
  /// returns; it should return early between two submaps once Stopping().
  class Work {
   public:
    virtual ~Work() = default;
    virtual void RunDue() noexcept = 0;
  };

  BackEndThread() = default;
  ~BackEndThread() { Stop(); }
  BackEndThread(const BackEndThread&) = delete;
  BackEndThread& operator=(const BackEndThread&) = delete;

  /// With `threaded`, makes the thread (it allocates: call before the plan is sealed); without,
  /// Post runs `work` on the caller's thread.
  [[nodiscard]] Status Start(Work& work, bool threaded);
  /// Front end: there is new work (call after the pipeline published it). Never blocks on the
  /// back end: the thread is woken, or, inline, the work runs here.
  void Post() noexcept;
  /// Front end: returns once every posted work has been run (lockstep, and before the end).
  void WaitIdle() noexcept;
  /// True when every posted work has been run (or the thread stopped).
  [[nodiscard]] bool Idle() const noexcept {
    return done_.load(std::memory_order_acquire) >= posted_.load(std::memory_order_acquire) ||
           stop_.load(std::memory_order_acquire);
  }
  /// True once Stop was called (Work::RunDue returns between submaps then).
  [[nodiscard]] bool Stopping() const noexcept { return stop_.load(std::memory_order_acquire); }
  /// The current RunDue finishes (its submap, not the ones queued behind it); the thread is
  /// joined. Idempotent.
  void Stop() noexcept;

 private:
  void Loop() noexcept;

  Work* work_ = nullptr;
  bool threaded_ = false;
  std::atomic<std::uint64_t> posted_{0}, done_{0};
  std::atomic<bool> stop_{false};
  // Only for waking: the state is in the atomics (the lock is taken empty before a notify).
  std::mutex mutex_;
  std::condition_variable to_worker_, to_poster_;
  std::thread thread_;
};

}  // namespace glossy::firmware_app
