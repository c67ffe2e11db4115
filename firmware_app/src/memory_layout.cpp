// SPDX-License-Identifier: MIT
#include "firmware_app/memory_layout.hpp"

#include <cstdint>
#include <string>

#include "alloc/spsc_queue.hpp"
#include "firmware_app/hal_thread.hpp"
#include "firmware_app/status_board.hpp"
#include "hal/dds/dds_hal.hpp"
#include "hal/messages.hpp"
#include "mission/pipeline.hpp"

namespace glossy::firmware_app {

Status PlanMemory(const config::Config& c, alloc::MemoryPlan& plan) {
  // The queues between glossyd's HAL thread and its front end (docs/runtime.md). The submap
  // hand-over between the front and back ends needs no line of its own: closed submaps wait in
  // their records (mission.store), at most queues.submap_depth of them.
  GLOSSY_RETURN_IF_ERROR(
      HalThread::AddToPlan(HalThreadOptionsFromConfig(c, HalPace::kLockstep, 0), plan));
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
