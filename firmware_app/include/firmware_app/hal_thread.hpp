// SPDX-License-Identifier: MIT
// glossyd's HAL thread (docs/runtime.md). It owns the backend (simulator, log or vehicle link):
// it sends the commands the mission thread queued, takes the backend's next sample and puts it in
// the bounded queue of its stream (full: the oldest sample is dropped and counted), so a slow
// back end never holds the sensors up. The mission thread takes the samples back in exactly the
// order the backend gave them (each carries its place in that order). The backend's ground
// truth, when it has any, travels in a queue of its own to the evaluation, never the pipeline.
//
// Four paces: inline (no thread: the mission thread drives the backend itself, the reference the
// others are tested against), lockstep (the thread steps the backend once for every sample the
// mission thread asks for, so a mission is bit-for-bit the inline one), paced (the backend at F
// times the rate of its stamps, as a vehicle delivers data) and live (as the backend delivers:
// a vehicle link).
#pragma once

#include <array>
#include <atomic>
#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <mutex>
#include <thread>

#include "alloc/memory_plan.hpp"
#include "alloc/resource_stats.hpp"
#include "alloc/spsc_queue.hpp"
#include "alloc/status.hpp"
#include "config/config.hpp"
#include "hal/interfaces.hpp"
#include "hal/messages.hpp"
#include "hal/truth.hpp"
#include "status/publisher.hpp"

namespace glossy::hal::replay {
class Recorder;
}

namespace glossy::firmware_app {

/// A queued item and its place in the backend's order.
template <class T>
struct Sequenced {
  std::uint64_t seq = 0;
  T item{};
};

/// How the backend is driven.
enum class HalPace : std::uint8_t { kInline, kLockstep, kPaced, kLive };
/// "inline", "lockstep", "paced" or "live".
[[nodiscard]] const char* HalPaceName(HalPace p) noexcept;

/// The HAL thread's queues and pace.
struct HalThreadOptions {
  HalPace pace = HalPace::kLockstep;
  double time_scale = 1.0;  ///< kPaced: samples at this many times the rate of their stamps.
  bool truth = false;       ///< Keep the backend's ground truth for the evaluation.
  std::size_t dvl_depth = 64, attitude_depth = 128, depth_depth = 64, sonar_depth = 32,
              status_depth = 16, command_depth = 8;
  /// Flush the recorder (when one is given) after this many sonar scans.
  std::uint32_t flush_every_scans = 100;
};

/// The depths of queues.* (the truth queue has the sonar's; truth unless hal.backend is dds).
[[nodiscard]] HalThreadOptions HalThreadOptionsFromConfig(const config::Config& c, HalPace pace,
                                                          double time_scale);

/// The queues, in the order QueueStats and QueueName number them.
inline constexpr std::size_t kHalQueueCount = 7;  ///< 5 streams, commands, truth.

/// The HAL thread. Next, Send and TrueScanOf are the mission thread's (one consumer); the rest
/// of the backend is touched only by the HAL thread once Start has run.
class HalThread final : public hal::TruthSink {
 public:
  HalThread() = default;
  ~HalThread() override;
  HalThread(const HalThread&) = delete;
  HalThread& operator=(const HalThread&) = delete;

  /// Adds the queue lines (queue.dvl … queue.commands, and queue.truth with `o.truth`).
  [[nodiscard]] static Status AddToPlan(const HalThreadOptions& o, alloc::MemoryPlan& plan);
  /// Takes the queues from the plan's lines. Give the backend this object as its TruthSink (or
  /// forward truth to OnTrueScan) and attach `recorder` (may be null) as the backend's observer
  /// before Start: it is flushed by whichever thread drives the backend.
  [[nodiscard]] Status Init(const HalThreadOptions& o, alloc::MemoryPlan& plan,
                            hal::SensorSource& source, hal::CommandSink& sink,
                            hal::replay::Recorder* recorder);
  /// Starts the thread (inline: nothing to start). Allocates: call before the plan is sealed.
  [[nodiscard]] Status Start();
  /// Stops and joins the thread, then sends the commands still queued (so a log holds every
  /// command the mission sent). The backend is the caller's again afterwards.
  void Stop() noexcept;

  /// Mission thread: the next sample, waiting up to `timeout_us` (kTimeout when none came);
  /// kEndOfStream or kError (with the backend's message) once the backend ended and every
  /// sample before was taken.
  hal::NextResult Next(hal::SensorSample& out, std::int64_t timeout_us) noexcept;
  /// Mission thread: queues a command for the backend; false when the queue is full (refused,
  /// counted in queue.commands' drops).
  bool Send(const hal::Trajectory& command) noexcept;
  /// Mission thread: the true scan of `scan` when the backend gave one (older ones are skipped).
  bool TrueScanOf(const hal::SonarScan& scan, hal::TrueScan& out) noexcept;

  /// The backend's stream counters, as last published by the thread driving it.
  /// Mission thread.
  [[nodiscard]] std::array<hal::StreamStats, hal::kStreamCount> StreamStats() noexcept;
  /// Capacity, use, high-water and drops of queue `i` (< kHalQueueCount).
  [[nodiscard]] alloc::ResourceStats QueueStats(std::size_t i) const noexcept;
  /// "queue.dvl" … "queue.commands", "queue.truth".
  [[nodiscard]] static const char* QueueName(std::size_t i) noexcept;
  /// Queues in use (the truth queue only with truth).
  [[nodiscard]] std::size_t QueueCount() const noexcept { return options_.truth ? 7 : 6; }
  /// Commands the backend's validation refused.
  [[nodiscard]] std::uint64_t CommandsRefused() const noexcept {
    return commands_refused_.load(std::memory_order_relaxed);
  }
  [[nodiscard]] HalPace Pace() const noexcept { return options_.pace; }
  /// Heap allocations made while driving the backend (malloc-level, on whichever thread).
  [[nodiscard]] std::uint64_t Allocations() const noexcept {
    return allocations_.load(std::memory_order_relaxed);
  }

  // TruthSink, called by the backend on the thread driving it.
  void OnTruePose(const hal::TruePose&) override {}
  void OnTrueScan(const hal::TrueScan& scan) override;

 private:
  void Run() noexcept;
  // Sends the queued commands, takes one sample from the backend (paced when asked) and queues
  // it; false when the backend ended (end_ says how) or the thread is stopping.
  bool ProduceOne(std::int64_t timeout_us) noexcept;
  bool ProduceCounted(std::int64_t timeout_us) noexcept;
  void DrainCommands() noexcept;
  void Push(const hal::SensorSample& s) noexcept;
  bool Take(hal::SensorSample& out) noexcept;
  bool PopStream(std::size_t k) noexcept;
  void WakeConsumer() noexcept;

  HalThreadOptions options_;
  hal::SensorSource* source_ = nullptr;
  hal::CommandSink* sink_ = nullptr;
  hal::replay::Recorder* recorder_ = nullptr;
  alloc::SpscQueue<Sequenced<hal::DvlSample>> dvl_;
  alloc::SpscQueue<Sequenced<hal::AttitudeSample>> attitude_;
  alloc::SpscQueue<Sequenced<hal::DepthSample>> depth_;
  alloc::SpscQueue<Sequenced<hal::SonarScan>> sonar_;
  alloc::SpscQueue<Sequenced<hal::VehicleStatus>> status_;
  alloc::SpscQueue<hal::Trajectory> commands_;
  alloc::SpscQueue<hal::TrueScan> truth_;
  std::thread thread_;
  bool started_ = false;

  // Producer side (the thread driving the backend).
  hal::SensorSample sample_{};
  std::uint64_t next_seq_ = 0;
  std::uint32_t scans_ = 0;
  std::int64_t pace_last_stamp_ = 0;
  double pace_due_us_ = 0;
  bool pace_started_ = false;
  hal::NextResult end_{};
  status::Publisher<std::array<hal::StreamStats, hal::kStreamCount>> stream_stats_;
  std::atomic<std::uint64_t> commands_refused_{0};
  std::atomic<std::uint64_t> allocations_{0};

  // Shared.
  std::atomic<std::uint64_t> published_{0};  // samples queued (their seq is below this)
  std::atomic<std::uint64_t> requested_{0};  // lockstep: samples the mission thread asked for
  std::atomic<bool> ended_{false};
  std::atomic<bool> stop_{false};
  std::mutex mutex_;
  std::condition_variable to_producer_, to_consumer_;

  // Consumer side (the mission thread): one sample looked ahead per stream.
  std::array<hal::SensorSample, hal::kStreamCount> ahead_{};
  std::array<std::uint64_t, hal::kStreamCount> ahead_seq_{};
  std::array<bool, hal::kStreamCount> have_ahead_{};
  std::uint64_t delivered_ = 0;
  std::array<hal::StreamStats, hal::kStreamCount> last_stream_stats_{};
  hal::TrueScan truth_ahead_{};
  bool have_truth_ahead_ = false;
};

}  // namespace glossy::firmware_app
