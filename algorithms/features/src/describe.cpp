// SPDX-License-Identifier: MIT
#include "features/describe.hpp"

namespace glossy::features {

Status Validate(const DescribeOptions& o) {
  GLOSSY_RETURN_IF_ERROR(CheckRadius(o.normal_radius_m, "normal radius"));
  GLOSSY_RETURN_IF_ERROR(Validate(o.harris));
  return CheckRadius(o.shot_radius_m, "shot radius");
}

}  // namespace glossy::features
