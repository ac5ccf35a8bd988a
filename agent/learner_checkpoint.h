// Learner checkpoints (docs/DESIGN.md "Transfer": the pre-trained checkpoint a transfer
// run loads). What a Trainer needs to continue exactly where it stopped, in the container of
// agent/checkpoint.h (magic, version, CRC-32, atomic write):
//   meta/*       the environment spec (observation/action size, task count, bounds, horizon) and the
//                learner's shape (variant, z size, latent size, actor count): refused on mismatch
//   config/*     the whole LearnerConfig (every key of its visit), so a frozen skill can be rebuilt from
//                the file alone (loadSkillLearner)
//   net/<n>/*    params and layer sizes of embedding, policy, critic, critic_target, inference (finite
//                only: a NaN/Inf weight throws CheckpointError and nothing is written)
//   adam/<n>/*   m, v, step count of the four optimizers
//   rng/*        the learner's, the replay sampler's and every actor's generator
//   actor/<k>/*  each actor's parameter snapshot (policy, embedding) and its next task
//   counters/*   updates, skipped updates, env steps, episodes
//   replay       optional: ReplayBuffer::save bytes
//
// Taken at episode boundaries, i.e. between two Trainer::train calls (train(env, budget) returns after an
// episode and the updates it allows). A study runner checkpoints every K updates by calling train in
// chunks: `for (b = step; ...; b += step) { trainer.train(env, b, ...); saveTrainerCheckpoint(...); }`.
//
// Resume. With the replay (with_replay = true), deterministic mode: load into a NEW Trainer built with the
// same spec, config and seed, and continuing gives bit-for-bit the parameters of the uninterrupted run
// (tests/learner_checkpoint_test.cpp). Metrics are identical too if the checkpoint falls on a metrics
// report (updates a multiple of trainer.metrics_period at the end of an episode); otherwise the per-report
// averages since the last report (returns, losses) are not stored and restart at zero. Without the replay
// the weights, optimizers, RNGs and counters are restored, but the learner samples from an empty (then
// refilling) buffer: NOT bit-identical, and the first updates after warm-up see only new episodes.
// Threaded mode never is bit-identical (thread scheduling); its checkpoints restore the same state.
#pragma once

#include <filesystem>
#include <memory>

#include "agent/checkpoint.h"
#include "agent/skill_learner.h"
#include "agent/trainer.h"

namespace skillspace::agent {

// Writes `trainer`'s full state to `path` atomically (does not change the trainer). Throws CheckpointError
// on non-finite weights or an I/O failure; the previous file at `path` is then untouched.
void saveTrainerCheckpoint(Trainer& trainer, const std::filesystem::path& path, bool with_replay);

// The in-memory form (tests, or a caller adding its own sections before Checkpoint::write).
Checkpoint makeTrainerCheckpoint(Trainer& trainer, bool with_replay);

// Restores `trainer` (built with the same spec and config; the seed does not matter) from `path`. Refuses
// (CheckpointError, the trainer unchanged) a corrupt file, or a shape mismatch naming which size differs:
//   "checkpoint 'run/ck.bin': observation size is 5 in the checkpoint, expected 4"
// The replay is restored only if the file holds one (otherwise the trainer's replay is left as it is).
void loadTrainerCheckpoint(Trainer& trainer, const std::filesystem::path& path);
void restoreTrainer(Trainer& trainer, const Checkpoint& checkpoint);

// The pre-training environment spec stored in a checkpoint's meta/* sections.
dynamics::EnvSpec checkpointSpec(const Checkpoint& checkpoint);
// The LearnerConfig stored in config/*.
LearnerConfig checkpointConfig(const Checkpoint& checkpoint);

// A SkillLearner rebuilt from a checkpoint alone (spec and config from meta/*, config/*), with every
// network's weights restored (optimizers and counters too; the learner's RNG as saved). For transfer:
// the frozen skill policy, its embedding and its shapes. Throws CheckpointError if the file is corrupt or
// its networks do not have the shapes its own config implies.
std::unique_ptr<SkillLearner> loadSkillLearner(const std::filesystem::path& path);
std::unique_ptr<SkillLearner> loadSkillLearner(const Checkpoint& checkpoint);

}  // namespace skillspace::agent
