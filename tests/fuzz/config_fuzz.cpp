// SPDX-License-Identifier: MIT
// libFuzzer target: a configuration file. Every input is a configuration or a list of located
// errors; nothing crashes, hangs or allocates without bound (deep nesting, overflowing numbers,
// repeated keys, huge keys: issue 17).
#include "config/config.hpp"
#include "fuzz_input.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string path = glossy::fuzz::InputFile(data, size, ".json");
  const glossy::config::LoadResult r = glossy::config::LoadConfig({path, {}});
  if (!r.ok() && r.errors.empty()) __builtin_trap();  // a refusal must say why
  return 0;
}
