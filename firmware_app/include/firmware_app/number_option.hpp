// SPDX-License-Identifier: MIT
// The one parser of numeric command-line options: a value is checked in the type it is used in.
#pragma once

#include <cstdint>
#include <limits>
#include <string_view>

#include "alloc/status.hpp"

namespace glossy::firmware_app {

/// The accepted values of a numeric option: [min, max], or (min, max] when min_open. For float
/// and double, infinite ends mean only "finite".
template <class T>
struct OptionRange {
  T min = std::numeric_limits<T>::lowest();
  T max = std::numeric_limits<T>::max();
  bool min_open = false;
};

/// Parses `text`, the whole of it, as the value of `option` ("--normal-radius") and checks it in
/// T, the type the program uses: float and double must be finite after the conversion (1e300 is
/// inf as a float), integers must be written as integers ("0.5" and "1e3" are refused) and fit T,
/// and the value must lie in `range`. The error names the option, what it needs (`noun`, e.g.
/// "seconds"; by default "a number" or "an integer"), the range and the text given:
/// "--max-iter needs an integer in [1, 1000000], not '0.5'". Instantiated for float, double, int
/// and std::uint64_t.
template <class T>
[[nodiscard]] Result<T> ParseOption(std::string_view option, const char* text, OptionRange<T> range,
                                    const char* noun = nullptr);

}  // namespace glossy::firmware_app
