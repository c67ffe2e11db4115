// SPDX-License-Identifier: MIT
#include "firmware_app/hal_thread.hpp"

#include <chrono>
#include <string>
#include <variant>

#include "alloc/allocation_counter.hpp"
#include "hal/replay/recorder.hpp"

namespace glossy::firmware_app {
namespace {

using Clock = std::chrono::steady_clock;

// The pacing clock: the HAL's monotonic one (the clock of a vehicle's stamps).
const hal::SteadyClock kSteady;

template <class T>
std::string QueueBasis(const char* depth_key) {
  return std::string("SpscQueue::RequiredBytes(") + depth_key + "), " + std::to_string(sizeof(T)) +
         " B items";
}

// Longest sleep of a paced producer between looks at the stop flag.
constexpr std::int64_t kPaceChunkUs = 20000;

}  // namespace

const char* HalPaceName(HalPace p) noexcept {
  switch (p) {
    case HalPace::kInline:
      return "inline";
    case HalPace::kLockstep:
      return "lockstep";
    case HalPace::kPaced:
      return "paced";
    case HalPace::kLive:
      return "live";
  }
  return "unknown";
}

HalThreadOptions HalThreadOptionsFromConfig(const config::Config& c, HalPace pace,
                                            double time_scale) {
  HalThreadOptions o;
  o.pace = pace;
  o.time_scale = time_scale;
  o.truth = c.hal.backend != config::HalBackend::kDds;
  o.dvl_depth = c.queues.dvl_depth;
  o.attitude_depth = c.queues.attitude_depth;
  o.depth_depth = c.queues.depth_depth;
  o.sonar_depth = c.queues.sonar_depth;
  o.status_depth = c.queues.status_depth;
  o.command_depth = c.queues.command_depth;
  o.flush_every_scans = static_cast<std::uint32_t>(c.capacities.scans_per_submap);
  return o;
}

const char* HalThread::QueueName(std::size_t i) noexcept {
  static constexpr const char* kNames[kHalQueueCount] = {
      "queue.dvl",    "queue.attitude", "queue.depth", "queue.sonar",
      "queue.status", "queue.commands", "queue.truth"};
  return i < kHalQueueCount ? kNames[i] : "unknown";
}

Status HalThread::AddToPlan(const HalThreadOptions& o, alloc::MemoryPlan& plan) {
  using alloc::SpscQueue;
  GLOSSY_RETURN_IF_ERROR(plan.Add("queue.dvl",
                                  SpscQueue<Sequenced<hal::DvlSample>>::RequiredBytes(o.dvl_depth),
                                  QueueBasis<Sequenced<hal::DvlSample>>("queues.dvl_depth")));
  GLOSSY_RETURN_IF_ERROR(plan.Add(
      "queue.attitude", SpscQueue<Sequenced<hal::AttitudeSample>>::RequiredBytes(o.attitude_depth),
      QueueBasis<Sequenced<hal::AttitudeSample>>("queues.attitude_depth")));
  GLOSSY_RETURN_IF_ERROR(
      plan.Add("queue.depth", SpscQueue<Sequenced<hal::DepthSample>>::RequiredBytes(o.depth_depth),
               QueueBasis<Sequenced<hal::DepthSample>>("queues.depth_depth")));
  GLOSSY_RETURN_IF_ERROR(
      plan.Add("queue.sonar", SpscQueue<Sequenced<hal::SonarScan>>::RequiredBytes(o.sonar_depth),
               QueueBasis<Sequenced<hal::SonarScan>>("queues.sonar_depth")));
  GLOSSY_RETURN_IF_ERROR(plan.Add(
      "queue.status", SpscQueue<Sequenced<hal::VehicleStatus>>::RequiredBytes(o.status_depth),
      QueueBasis<Sequenced<hal::VehicleStatus>>("queues.status_depth")));
  GLOSSY_RETURN_IF_ERROR(plan.Add("queue.commands",
                                  SpscQueue<hal::Trajectory>::RequiredBytes(o.command_depth),
                                  QueueBasis<hal::Trajectory>("queues.command_depth")));
  if (o.truth) {
    // One more than the sonar's: the mission thread holds a scan looked ahead outside its queue.
    GLOSSY_RETURN_IF_ERROR(plan.Add("queue.truth",
                                    SpscQueue<hal::TrueScan>::RequiredBytes(o.sonar_depth + 1),
                                    QueueBasis<hal::TrueScan>("queues.sonar_depth + 1") +
                                        ", the simulator's ground truth for the evaluation"));
  }
  return Status::Ok();
}

Status HalThread::Init(const HalThreadOptions& o, alloc::MemoryPlan& plan,
                       hal::SensorSource& source, hal::CommandSink& sink,
                       hal::replay::Recorder* recorder) {
  if (source_ != nullptr) {
    return Status::Error(ErrorCode::kFailedPrecondition, "HAL thread: Init called twice");
  }
  if (o.pace == HalPace::kPaced && !(o.time_scale > 0)) {
    return Status::Error(ErrorCode::kInvalidArgument, "HAL thread: a paced HAL needs a time scale");
  }
  options_ = o;
  auto init = [&plan](auto& queue, const char* line, std::size_t depth) -> Status {
    alloc::Arena* arena = plan.Get(line);
    if (arena == nullptr) {
      return Status::Error(ErrorCode::kFailedPrecondition, "memory plan has no line %s", line);
    }
    return queue.Init(*arena, depth);
  };
  GLOSSY_RETURN_IF_ERROR(init(dvl_, "queue.dvl", o.dvl_depth));
  GLOSSY_RETURN_IF_ERROR(init(attitude_, "queue.attitude", o.attitude_depth));
  GLOSSY_RETURN_IF_ERROR(init(depth_, "queue.depth", o.depth_depth));
  GLOSSY_RETURN_IF_ERROR(init(sonar_, "queue.sonar", o.sonar_depth));
  GLOSSY_RETURN_IF_ERROR(init(status_, "queue.status", o.status_depth));
  GLOSSY_RETURN_IF_ERROR(init(commands_, "queue.commands", o.command_depth));
  if (o.truth) GLOSSY_RETURN_IF_ERROR(init(truth_, "queue.truth", o.sonar_depth + 1));
  source_ = &source;
  sink_ = &sink;
  recorder_ = recorder;
  stream_stats_.Publish({});
  return Status::Ok();
}

HalThread::~HalThread() { Stop(); }

Status HalThread::Start() {
  if (source_ == nullptr) {
    return Status::Error(ErrorCode::kFailedPrecondition, "HAL thread: Start before Init");
  }
  if (options_.pace == HalPace::kInline || started_) return Status::Ok();
  thread_ = std::thread([this] { Run(); });
  started_ = true;
  return Status::Ok();
}

void HalThread::Stop() noexcept {
  if (started_) {
    stop_.store(true, std::memory_order_release);
    { const std::lock_guard<std::mutex> lock(mutex_); }
    to_producer_.notify_all();
    to_consumer_.notify_all();
    thread_.join();
    started_ = false;
  }
  // The backend is this thread's now: the commands still queued go out (and into a log).
  if (sink_ != nullptr) DrainCommands();
}

void HalThread::Run() noexcept {
  const std::int64_t timeout_us = options_.pace == HalPace::kLive ? 100000 : 0;
  while (!stop_.load(std::memory_order_acquire)) {
    if (options_.pace == HalPace::kLockstep) {
      std::unique_lock<std::mutex> lock(mutex_);
      to_producer_.wait(lock, [this] {
        return stop_.load(std::memory_order_acquire) ||
               requested_.load(std::memory_order_acquire) > next_seq_;
      });
      if (stop_.load(std::memory_order_acquire)) break;
    }
    if (!ProduceOne(timeout_us)) break;
  }
}

void HalThread::DrainCommands() noexcept {
  hal::Trajectory command;
  while (commands_.TryPop(command)) {
    if (!sink_->Send(command).ok()) commands_refused_.fetch_add(1, std::memory_order_relaxed);
  }
}

bool HalThread::ProduceOne(std::int64_t timeout_us) noexcept {
  const alloc::ScopedAllocationCounter count;
  const bool more = ProduceCounted(timeout_us);
  allocations_.fetch_add(count.allocations(), std::memory_order_relaxed);
  return more;
}

bool HalThread::ProduceCounted(std::int64_t timeout_us) noexcept {
  DrainCommands();
  const hal::NextResult r = source_->Next(sample_, timeout_us);
  stream_stats_.Publish({source_->Stats(hal::Stream::kDvl), source_->Stats(hal::Stream::kAttitude),
                         source_->Stats(hal::Stream::kDepth), source_->Stats(hal::Stream::kSonar),
                         source_->Stats(hal::Stream::kStatus)});
  if (r.outcome == hal::NextOutcome::kTimeout) return true;
  if (r.outcome != hal::NextOutcome::kSample) {
    end_ = r;
    ended_.store(true, std::memory_order_release);
    WakeConsumer();
    return false;
  }
  if (options_.time_scale > 0 && options_.pace != HalPace::kLive) {
    // This sample is due (stamp − first stamp) / time_scale after the first one.
    // Each sample is due its stamp step after the previous one (scaled), the step clamped to
    // [0, 1 s], so that a backwards or wild stamp (a log's) costs at most a second.
    const std::int64_t stamp = hal::StampOf(sample_);
    if (!pace_started_) {
      pace_started_ = true;
      pace_due_us_ = static_cast<double>(kSteady.NowUs());
    } else {
      std::int64_t step = 0;
      if (__builtin_sub_overflow(stamp, pace_last_stamp_, &step) || step < 0) step = 0;
      pace_due_us_ += static_cast<double>(step < 1000000 ? step : 1000000) / options_.time_scale;
    }
    pace_last_stamp_ = stamp;
    const auto due = static_cast<std::int64_t>(pace_due_us_);
    for (std::int64_t wait = due - kSteady.NowUs(); wait > 0; wait = due - kSteady.NowUs()) {
      if (stop_.load(std::memory_order_acquire)) return false;
      std::this_thread::sleep_for(
          std::chrono::microseconds(wait < kPaceChunkUs ? wait : kPaceChunkUs));
    }
  }
  Push(sample_);
  if (recorder_ != nullptr && std::holds_alternative<hal::SonarScan>(sample_) &&
      ++scans_ % options_.flush_every_scans == 0) {
    (void)recorder_->Flush();  // a killed mission leaves its log to about here
  }
  return true;
}

void HalThread::Push(const hal::SensorSample& s) noexcept {
  const std::uint64_t seq = next_seq_++;
  std::visit(
      [&](const auto& x) {
        using T = std::decay_t<decltype(x)>;
        const Sequenced<T> item{seq, x};
        if constexpr (std::is_same_v<T, hal::DvlSample>) {
          dvl_.PushOverwrite(item);
        } else if constexpr (std::is_same_v<T, hal::AttitudeSample>) {
          attitude_.PushOverwrite(item);
        } else if constexpr (std::is_same_v<T, hal::DepthSample>) {
          depth_.PushOverwrite(item);
        } else if constexpr (std::is_same_v<T, hal::SonarScan>) {
          sonar_.PushOverwrite(item);
        } else {
          status_.PushOverwrite(item);
        }
      },
      s);
  published_.store(seq + 1, std::memory_order_release);
  WakeConsumer();
}

void HalThread::WakeConsumer() noexcept {
  if (options_.pace == HalPace::kInline) return;
  { const std::lock_guard<std::mutex> lock(mutex_); }
  to_consumer_.notify_one();
}

void HalThread::OnTrueScan(const hal::TrueScan& scan) {
  if (options_.truth) truth_.PushOverwrite(scan);
}

bool HalThread::PopStream(std::size_t k) noexcept {
  auto pop = [this, k]<class T>(alloc::SpscQueue<Sequenced<T>>& queue) {
    Sequenced<T> item;
    if (!queue.TryPop(item)) return false;
    ahead_[k] = item.item;
    ahead_seq_[k] = item.seq;
    return true;
  };
  switch (static_cast<hal::Stream>(k)) {
    case hal::Stream::kDvl:
      return pop(dvl_);
    case hal::Stream::kAttitude:
      return pop(attitude_);
    case hal::Stream::kDepth:
      return pop(depth_);
    case hal::Stream::kSonar:
      return pop(sonar_);
    case hal::Stream::kStatus:
      return pop(status_);
  }
  return false;
}

bool HalThread::Take(hal::SensorSample& out) noexcept {
  // Every sample numbered below `published` is in its queue (or was dropped), so the oldest
  // looked-ahead sample below it is the next one in the backend's order.
  const std::uint64_t published = published_.load(std::memory_order_acquire);
  std::size_t best = hal::kStreamCount;
  for (std::size_t k = 0; k < hal::kStreamCount; ++k) {
    if (!have_ahead_[k]) have_ahead_[k] = PopStream(k);
    if (have_ahead_[k] && ahead_seq_[k] < published &&
        (best == hal::kStreamCount || ahead_seq_[k] < ahead_seq_[best])) {
      best = k;
    }
  }
  if (best == hal::kStreamCount) return false;
  out = ahead_[best];
  have_ahead_[best] = false;
  ++delivered_;
  return true;
}

hal::NextResult HalThread::Next(hal::SensorSample& out, std::int64_t timeout_us) noexcept {
  if (Take(out)) return {};
  if (options_.pace == HalPace::kInline) {
    // The mission thread drives the backend itself.
    if (ended_.load(std::memory_order_relaxed)) return end_;
    if (!ProduceOne(timeout_us)) return end_;
    if (Take(out)) return {};
    return {hal::NextOutcome::kTimeout, {}};
  }
  if (options_.pace == HalPace::kLockstep &&
      requested_.load(std::memory_order_relaxed) == delivered_) {
    requested_.store(delivered_ + 1, std::memory_order_release);
    { const std::lock_guard<std::mutex> lock(mutex_); }
    to_producer_.notify_one();
  }
  const auto deadline = Clock::now() + std::chrono::microseconds(timeout_us);
  for (;;) {
    const std::uint64_t seen = published_.load(std::memory_order_acquire);
    const bool ended = ended_.load(std::memory_order_acquire);
    if (Take(out)) return {};
    if (ended) return end_;
    std::unique_lock<std::mutex> lock(mutex_);
    const bool woke = to_consumer_.wait_until(lock, deadline, [&] {
      return published_.load(std::memory_order_acquire) != seen ||
             ended_.load(std::memory_order_acquire) || stop_.load(std::memory_order_acquire);
    });
    if (!woke || stop_.load(std::memory_order_acquire)) return {hal::NextOutcome::kTimeout, {}};
  }
}

bool HalThread::Send(const hal::Trajectory& command) noexcept { return commands_.TryPush(command); }

bool HalThread::TrueScanOf(const hal::SonarScan& scan, hal::TrueScan& out) noexcept {
  if (!options_.truth) return false;
  for (;;) {
    if (!have_truth_ahead_) {
      if (!truth_.TryPop(truth_ahead_)) return false;
      have_truth_ahead_ = true;
    }
    if (truth_ahead_.stamp_us < scan.stamp_us ||
        (truth_ahead_.stamp_us == scan.stamp_us && truth_ahead_.seq != scan.seq)) {
      have_truth_ahead_ = false;  // an older scan's (its scan was refused or dropped)
      continue;
    }
    if (truth_ahead_.stamp_us != scan.stamp_us) return false;  // newer: keep it for its scan
    out = truth_ahead_;
    have_truth_ahead_ = false;
    return true;
  }
}

std::array<hal::StreamStats, hal::kStreamCount> HalThread::StreamStats() noexcept {
  // A read that kept overlapping publishes leaves the last whole copy in place.
  std::array<hal::StreamStats, hal::kStreamCount> s{};
  if (stream_stats_.TryRead(s)) last_stream_stats_ = s;
  return last_stream_stats_;
}

alloc::ResourceStats HalThread::QueueStats(std::size_t i) const noexcept {
  switch (i) {
    case 0:
      return dvl_.Stats();
    case 1:
      return attitude_.Stats();
    case 2:
      return depth_.Stats();
    case 3:
      return sonar_.Stats();
    case 4:
      return status_.Stats();
    case 5:
      return commands_.Stats();
    case 6:
      return truth_.Stats();
    default:
      return {};
  }
}

}  // namespace glossy::firmware_app
