// SPDX-License-Identifier: MIT
// libFuzzer target: a survey file (JSON waypoints) in a fixed world.
#include "fuzz_input.hpp"
#include "hal/sim/surveys.hpp"
#include "hal/sim/world.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace glossy;
  static const hal::sim::World world = [] {
    hal::sim::World w;
    if (!hal::sim::ParseWorld(
             R"({"bounds": {"min": [-5, -5, -1], "max": [5, 5, 4]}, "objects": []})", "box", ".", w)
             .ok())
      __builtin_trap();
    return w;
  }();
  const std::string path = fuzz::InputFile(data, size, ".json");
  hal::Trajectory t;
  const Status s = hal::sim::MakeSurvey(path, world, 0.3, t);
  if (!s.ok() && s.message().empty()) __builtin_trap();
  return 0;
}
