// SPDX-License-Identifier: MIT
#include "status/snapshot.hpp"

#include <algorithm>

namespace glossy::status {

void Name::Set(std::string_view s) noexcept {
  const std::size_t n = std::min(s.size(), kCapacity);
  std::copy_n(s.data(), n, text.data());
  std::fill(text.begin() + static_cast<std::ptrdiff_t>(n), text.end(), '\0');
}

std::string_view Name::view() const noexcept {
  const auto end = std::find(text.begin(), text.end(), '\0');
  return {text.data(), static_cast<std::size_t>(end - text.begin())};
}

std::string_view ModeName(Mode mode) noexcept {
  switch (mode) {
    case Mode::kStarting:
      return "starting";
    case Mode::kExplore:
      return "explore";
    case Mode::kRevisit:
      return "revisit";
    case Mode::kHold:
      return "hold";
    case Mode::kDone:
      return "done";
  }
  return "unknown";
}

}  // namespace glossy::status
