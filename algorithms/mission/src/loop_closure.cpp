// SPDX-License-Identifier: MIT
#include "mission/loop_closure.hpp"
