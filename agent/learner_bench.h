// `skillspace bench learner`: the time of one learner update at the paper's sizes (obs 34, action 9, z 3,
// T = 2 and 4, batches 32 × 8 and 32 × 1, M = 1 and 4, H = 3) and per part, with the achieved GFLOP/s of the
// matrix products (their FLOPs: SkillLearnerT::updateFlops, agent/README.md "Performance").
#pragma once

#include <ostream>

namespace skillspace::agent {

// csv: columns benchmark,tasks,sequences,sequence_length,action_samples,median_us,gflops
// (benchmark: full_update | noise | critic | actor | inference | apply; gflops is empty for the parts without
// matrix products: noise, apply). updates: timed updates after a warm-up (>= 200).
// Shapes: T in {2, 4} x N in {8, 1} x M in {1, 4} at 32 sequences, or the list in the environment variable
// SKILLSPACE_LEARNER_BENCH="T:BxN:M ..." (e.g. "4:32x8:1 16:32x16:1"; std::invalid_argument if malformed).
void benchLearner(bool csv, std::ostream& out, int updates = 200);

}  // namespace skillspace::agent
