// SPDX-License-Identifier: MIT
#include "firmware_app/append_format.hpp"

#include <algorithm>
#include <cstdarg>
#include <cstdio>

namespace glossy::firmware_app {

void AppendFormat(std::string& out, const char* format, ...) {
  char buffer[1024];
  std::va_list args;
  va_start(args, format);
  const int n = std::vsnprintf(buffer, sizeof buffer, format, args);
  va_end(args);
  if (n > 0) {
    out.append(buffer, std::min<std::size_t>(static_cast<std::size_t>(n), sizeof buffer - 1));
  }
}

}  // namespace glossy::firmware_app
