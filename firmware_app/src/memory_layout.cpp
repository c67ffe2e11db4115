// SPDX-License-Identifier: MIT
#include "firmware_app/memory_layout.hpp"

#include <cstdint>
#include <string>

#include "alloc/spsc_queue.hpp"
#include "firmware_app/status_board.hpp"
#include "hal/dds/dds_hal.hpp"
#include "hal/messages.hpp"
#include "mission/pipeline.hpp"

namespace glossy::firmware_app {

// The basis of a queue line: SpscQueue's own size for the configured depth.
template <class T>
std::string QueueBasis(const char* depth_key) {
  return std::string("SpscQueue::RequiredBytes(") + depth_key + "), " + std::to_string(sizeof(T)) +
         " B items";
}

Status PlanMemory(const config::Config& c, alloc::MemoryPlan& plan) {
  const auto& q = c.queues;
  struct Line {
    const char* name;
    std::size_t bytes;
    std::string basis;
  };
  // The queues between the threads of the runtime (issue 13) and the submap hand-over.
  const Line lines[] = {
      {"queue.dvl", alloc::SpscQueue<hal::DvlSample>::RequiredBytes(q.dvl_depth),
       QueueBasis<hal::DvlSample>("queues.dvl_depth")},
      {"queue.attitude", alloc::SpscQueue<hal::AttitudeSample>::RequiredBytes(q.attitude_depth),
       QueueBasis<hal::AttitudeSample>("queues.attitude_depth")},
      {"queue.depth", alloc::SpscQueue<hal::DepthSample>::RequiredBytes(q.depth_depth),
       QueueBasis<hal::DepthSample>("queues.depth_depth")},
      {"queue.sonar", alloc::SpscQueue<hal::SonarScan>::RequiredBytes(q.sonar_depth),
       QueueBasis<hal::SonarScan>("queues.sonar_depth")},
      {"queue.commands", alloc::SpscQueue<hal::Trajectory>::RequiredBytes(q.command_depth),
       QueueBasis<hal::Trajectory>("queues.command_depth")},
      {"queue.submaps", alloc::SpscQueue<std::uint32_t>::RequiredBytes(q.submap_depth),
       QueueBasis<std::uint32_t>("queues.submap_depth")},
  };
  for (const Line& line : lines) {
    GLOSSY_RETURN_IF_ERROR(plan.Add(line.name, line.bytes, line.basis));
  }
  // Every component of the mission, each by its own RequiredBytes (sizes do not depend on
  // where the mission starts).
  GLOSSY_RETURN_IF_ERROR(mission::Pipeline::AddToPlan(
      mission::PipelineOptionsFromConfig(c, Eigen::Vector3d::Zero()), plan));
  // What the status server shows, and the server itself when web.enabled.
  GLOSSY_RETURN_IF_ERROR(PlanStatus(c, plan));
  // The DDS link's per-stream buffers (DdsHal::Open takes them from this line), when the HAL is
  // DDS. Its depth is 32 bits, so the size cannot overflow.
  if (c.hal.backend == config::HalBackend::kDds) {
    GLOSSY_RETURN_IF_ERROR(
        plan.Add("hal.dds", hal::dds::DdsHal::RequiredBytes(hal::dds::DdsOptionsFromConfig(c)),
                 "DdsHal::RequiredBytes(5 streams x buffer_depth SensorSamples)"));
  }
  return Status::Ok();
}

}  // namespace glossy::firmware_app
