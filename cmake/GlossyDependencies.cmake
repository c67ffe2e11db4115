# SPDX-License-Identifier: MIT
# Every dependency comes from a Debian 12 package (scripts/setup.sh installs them).
find_package(Threads REQUIRED)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
# Lets tests forbid Eigen's heap (tests/support/no_allocation.hpp); defined for every target so
# that all translation units see one definition of Eigen's allocation functions.
add_compile_definitions(EIGEN_RUNTIME_NO_MALLOC)
find_package(nlohmann_json 3.11 REQUIRED)
find_package(GTest REQUIRED)
find_package(benchmark REQUIRED)
find_package(octomap REQUIRED)
find_package(ccd REQUIRED)
find_package(fcl REQUIRED)
find_package(CycloneDDS REQUIRED)
find_package(civetweb REQUIRED)
