// SPDX-License-Identifier: MIT
// printf into a std::string, for the writers of mission outputs and evaluation tables (never on
// the per-scan path: it may allocate).
#pragma once

#include <string>

namespace glossy::firmware_app {

/// Appends printf(format, ...) to `out`; output past 1023 characters is cut.
__attribute__((format(printf, 2, 3))) void AppendFormat(std::string& out, const char* format, ...);

}  // namespace glossy::firmware_app
