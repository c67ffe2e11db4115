// SPDX-License-Identifier: MIT
// libFuzzer target: a vocabulary file.
#include "fuzz_input.hpp"
#include "saliency/vocabulary.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string path = glossy::fuzz::InputFile(data, size, ".vocab");
  const auto v = glossy::saliency::Vocabulary::Load(path);
  if (!v.ok() && v.status().message().empty()) __builtin_trap();
  return 0;
}
