// SPDX-License-Identifier: MIT
#include "policy/policy.hpp"
