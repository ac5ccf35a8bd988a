// `skillspace bench learner`: the time of one learner update at the paper's sizes (obs 34, action 9, z 3,
// T = 2 and 4, batches 32 × 8 and 32 × 1, M = 1 and 4, H = 3) and per part, with the achieved GFLOP/s.
#pragma once

#include <ostream>

namespace skillspace::agent {

// csv: columns benchmark,tasks,sequences,sequence_length,action_samples,median_us,gflops
// (benchmark: full_update | critic | actor | inference). updates: timed updates after a warm-up (>= 200).
void benchLearner(bool csv, std::ostream& out, int updates = 200);

}  // namespace skillspace::agent
