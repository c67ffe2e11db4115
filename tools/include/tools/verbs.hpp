// SPDX-License-Identifier: MIT
#pragma once

#include <string>

#include "firmware_app/startup.hpp"

namespace glossy::tools {

/// Prints "glossy VERB: MESSAGE" and the verb's usage text to stderr; returns the usage exit code.
int UsageError(const char* verb, const std::string& message, const char* usage);

/// `glossy config check|print [--config FILE] [--set path=value]...`
int RunConfig(int argc, char** argv);

/// `glossy posegraph optimize|marginals IN.g2o ...`
int RunPosegraph(int argc, char** argv);

/// `glossy features IN.(pcd|ply) ... -o PREFIX`
int RunFeatures(int argc, char** argv);

/// `glossy vocab build|info ...`
int RunVocab(int argc, char** argv);

/// `glossy icp SOURCE TARGET ...`
int RunIcp(int argc, char** argv);

/// `glossy sim [--world FILE] [--seed N] [--survey ...] [--duration S] [--record LOG] [--dds]`
int RunSim(int argc, char** argv);

/// `glossy log info|export LOG ...`
int RunLog(int argc, char** argv);

/// `glossy map LOG --poses deadreckoning|true --out DIR`
int RunMap(int argc, char** argv);

/// `glossy eval --world FILE[,FILE...] --methods M[,M...] --seeds A-B --out DIR ...`: every
/// (world, method, seed) mission as a glossyd process, then Table I, results.csv and the figures;
/// `glossy eval --compare DIR_A DIR_B`: the change between two evaluations.
int RunEval(int argc, char** argv);

/// `glossy bench [SUITE] [Google Benchmark options]`: runs the suites whose name starts with
/// SUITE ("alloc"), or all of them.
int RunBench(int argc, char** argv);

}  // namespace glossy::tools
