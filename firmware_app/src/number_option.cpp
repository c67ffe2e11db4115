// SPDX-License-Identifier: MIT
#include "firmware_app/number_option.hpp"

#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <string>
#include <type_traits>

#include "io/file.hpp"

namespace glossy::firmware_app {
namespace {

template <class T>
std::string Bound(T v) {
  if constexpr (std::is_floating_point_v<T>) {
    char b[32];
    std::snprintf(b, sizeof b, "%g", static_cast<double>(v));
    return b;
  } else {
    return std::to_string(v);
  }
}

template <class T>
Status Refuse(std::string_view option, const char* text, const OptionRange<T>& range,
              const char* noun) {
  std::string need;
  if constexpr (std::is_floating_point_v<T>) {
    if (!std::isfinite(range.min) && !std::isfinite(range.max)) {
      need = noun != nullptr ? noun : "a finite number";
    }
  }
  if (need.empty()) {
    need = noun != nullptr ? noun : (std::is_floating_point_v<T> ? "a number" : "an integer");
    need += " in ";
    need += range.min_open ? "(" : "[";
    need += Bound(range.min);
    need += ", ";
    need += Bound(range.max);
    need += "]";
  }
  const std::string given = io::Abbreviate(text == nullptr ? "" : text, 40);
  return Status::Error(ErrorCode::kInvalidArgument, "%.*s needs %s, not '%s'",
                       static_cast<int>(option.size()), option.data(), need.c_str(), given.c_str());
}

}  // namespace

template <class T>
Result<T> ParseOption(std::string_view option, const char* text, OptionRange<T> range,
                      const char* noun) {
  if (text == nullptr || *text == '\0') return Refuse(option, text, range, noun);
  const std::size_t length = std::strlen(text);
  T value{};
  if constexpr (std::is_floating_point_v<T>) {
    // Parsed as double, then checked again as T: a float option's 1e300 is inf, 1e-50 is 0.
    char* end = nullptr;
    const double d = std::strtod(text, &end);
    if (end != text + length || !std::isfinite(d)) return Refuse(option, text, range, noun);
    // Converting a double beyond T's range is undefined behaviour: refuse it before the cast.
    if (std::fabs(d) > static_cast<double>(std::numeric_limits<T>::max())) {
      return Refuse(option, text, range, noun);
    }
    value = static_cast<T>(d);
    if (!std::isfinite(value)) return Refuse(option, text, range, noun);
  } else {
    const char* begin = text[0] == '+' ? text + 1 : text;
    const auto [end, ec] = std::from_chars(begin, text + length, value);
    if (ec != std::errc() || end != text + length) return Refuse(option, text, range, noun);
  }
  const bool low = range.min_open ? !(value > range.min) : !(value >= range.min);
  if (low || !(value <= range.max)) return Refuse(option, text, range, noun);
  return value;
}

template Result<float> ParseOption<float>(std::string_view, const char*, OptionRange<float>,
                                          const char*);
template Result<double> ParseOption<double>(std::string_view, const char*, OptionRange<double>,
                                            const char*);
template Result<int> ParseOption<int>(std::string_view, const char*, OptionRange<int>, const char*);
template Result<std::uint64_t> ParseOption<std::uint64_t>(std::string_view, const char*,
                                                          OptionRange<std::uint64_t>, const char*);

}  // namespace glossy::firmware_app
