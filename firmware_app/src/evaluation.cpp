// SPDX-License-Identifier: MIT
#include "firmware_app/evaluation.hpp"
