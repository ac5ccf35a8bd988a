// Learner checkpoints: a Trainer's full state in the container of agent/checkpoint.h.
#include "agent/learner_checkpoint.h"

#include <initializer_list>
#include <sstream>
#include <string>
#include <vector>

namespace skillspace::agent {

namespace {

// --- the LearnerConfig through its visit (config/<dotted key>) ---
struct ConfigPut {
  Checkpoint& ck;
  std::string prefix;
  std::string key(const char* k) const { return "config/" + prefix + k; }
  void field(const char* k, int& v, int, int) { ck.putInt(key(k), v); }
  void field(const char* k, double& v, double, double) { ck.putVector(key(k), Eigen::VectorXd::Constant(1, v)); }
  void field(const char* k, bool& v) { ck.putInt(key(k), v ? 1 : 0); }
  void field(const char* k, std::string& v, std::initializer_list<const char*>) { ck.putString(key(k), v); }
  void field(const char* k, std::string& v) { ck.putString(key(k), v); }
  template <class E, std::enable_if_t<IsChoice<E>::value, int> = 0>
  void field(const char* k, E& v) {
    ck.putString(key(k), toString(v));
  }
  void field(const char* k, std::vector<int>& v, int, int) {
    Eigen::VectorXd x(v.size());
    for (std::size_t i = 0; i < v.size(); ++i) x[i] = v[i];
    ck.putVector(key(k), x);
  }
  void field(const char* k, std::vector<double>& v, double, double) {
    ck.putVector(key(k), Eigen::Map<const Eigen::VectorXd>(v.data(), v.size()));
  }
  template <class S>
  void section(const char* k, S& sub) {
    ConfigPut w{ck, prefix + k + "."};
    sub.visit(w);
  }
};

// Missing keys keep their defaults (a checkpoint written before a key existed).
struct ConfigGet {
  const Checkpoint& ck;
  std::string prefix;
  std::string key(const char* k) const { return "config/" + prefix + k; }
  void field(const char* k, int& v, int, int) {
    if (ck.has(key(k))) v = static_cast<int>(ck.getInt(key(k)));
  }
  void field(const char* k, double& v, double, double) {
    if (ck.has(key(k))) v = ck.getVector<double>(key(k))[0];
  }
  void field(const char* k, bool& v) {
    if (ck.has(key(k))) v = ck.getInt(key(k)) != 0;
  }
  void field(const char* k, std::string& v, std::initializer_list<const char*>) { field(k, v); }
  void field(const char* k, std::string& v) {
    if (ck.has(key(k))) v = ck.getString(key(k));
  }
  template <class E, std::enable_if_t<IsChoice<E>::value, int> = 0>
  void field(const char* k, E& v) {
    if (ck.has(key(k)) && !fromString(ck.getString(key(k)), v))
      throw CheckpointError("checkpoint " + key(k) + " = \"" + ck.getString(key(k)) + "\" is not one of " + choiceList<E>());
  }
  void field(const char* k, std::vector<int>& v, int, int) {
    if (!ck.has(key(k))) return;
    const Eigen::VectorXd x = ck.getVector<double>(key(k));
    v.assign(x.size(), 0);
    for (Eigen::Index i = 0; i < x.size(); ++i) v[i] = static_cast<int>(x[i]);
  }
  void field(const char* k, std::vector<double>& v, double, double) {
    if (!ck.has(key(k))) return;
    const Eigen::VectorXd x = ck.getVector<double>(key(k));
    v.assign(x.data(), x.data() + x.size());
  }
  template <class S>
  void section(const char* k, S& sub) {
    ConfigGet r{ck, prefix + k + "."};
    sub.visit(r);
  }
};

const char* const kNets[] = {"embedding", "policy", "critic", "critic_target", "inference"};

std::vector<Mlp<float>*> netsOf(LearnerStateRefs<float>& s) {
  return {&s.embedding, &s.policy, &s.critic, &s.critic_target, &s.inference};
}
std::vector<Adam<float>*> adamsOf(LearnerStateRefs<float>& s) {
  return {&s.embedding_adam, &s.policy_adam, &s.critic_adam, &s.inference_adam};
}
const char* const kAdams[] = {"embedding", "policy", "critic", "inference"};
const int kAdamNet[] = {0, 1, 2, 4};  // the network (index into kNets) each optimizer steps

Eigen::VectorXd layerSizes(const Mlp<float>& net) {
  Eigen::VectorXd x(net.layerSizes().size());
  for (std::size_t i = 0; i < net.layerSizes().size(); ++i) x[i] = net.layerSizes()[i];
  return x;
}

std::string joinSizes(const Eigen::VectorXd& x) {
  if (x.size() == 0) return "(none)";
  std::string s;
  for (Eigen::Index i = 0; i < x.size(); ++i) s += (i ? "-" : "") + std::to_string(static_cast<long long>(x[i]));
  return s;
}

[[noreturn]] void refuse(const Checkpoint& ck, const std::string& what) {
  throw CheckpointError("checkpoint '" + ck.source() + "': " + what);
}

void putMeta(Checkpoint& ck, const SkillLearner& l) {
  const dynamics::EnvSpec& spec = l.spec();
  ck.putString("meta/kind", "skillspace-trainer");
  ck.putString("meta/env_name", spec.name);
  ck.putInt("meta/observation_size", spec.observation_size);
  ck.putInt("meta/action_size", spec.action_size);
  ck.putInt("meta/task_count", spec.task_count);
  ck.putInt("meta/horizon", spec.horizon);
  ck.putVector("meta/control_period", Eigen::VectorXd::Constant(1, spec.control_period));
  ck.putVector("meta/action_low", spec.action_low);
  ck.putVector("meta/action_high", spec.action_high);
  ck.putString("meta/variant", toString(l.config().variant));
  ck.putInt("meta/z_size", l.zSize());
  ck.putInt("meta/latent_size", l.latentSize());
}

// The sizes that must agree before any weight is looked at (the first mismatch is named).
void checkMeta(const Checkpoint& ck, const SkillLearner& l) {
  if (!ck.has("meta/kind") || ck.getString("meta/kind") != "skillspace-trainer")
    refuse(ck, "not a learner checkpoint (no meta/kind = skillspace-trainer)");
  ck.requireInt("meta/observation_size", l.observationSize(), "observation size");
  ck.requireInt("meta/action_size", l.actionSize(), "action size");
  ck.requireInt("meta/task_count", l.taskCount(), "task count");
  const std::string variant = ck.getString("meta/variant");
  if (variant != toString(l.config().variant))
    refuse(ck, "learner variant is " + variant + " in the checkpoint, expected " + toString(l.config().variant));
  ck.requireInt("meta/z_size", l.zSize(), "z size (embedding.z_size)");
  ck.requireInt("meta/latent_size", l.latentSize(), "policy latent (conditioning) size");
}

void putNet(Checkpoint& ck, const std::string& name, const Mlp<float>& net) {
  ck.putVector("net/" + name + "/layers", layerSizes(net));
  ck.putVector("net/" + name + "/params", net.params(), /*require_finite=*/true);
}

void checkNet(const Checkpoint& ck, const std::string& name, const Mlp<float>& net) {
  const Eigen::VectorXd want = layerSizes(net);
  const Eigen::VectorXd got = ck.getVector<double>("net/" + name + "/layers");
  if (got.size() != want.size() || got != want)
    refuse(ck, name + " network layer sizes are " + joinSizes(got) + " in the checkpoint, expected " +
                   joinSizes(want) + " (input-hidden...-output)");
  ck.requireShape("net/" + name + "/params", net.paramCount(), 1, name + " parameter count");
}

}  // namespace

Checkpoint makeTrainerCheckpoint(Trainer& trainer, bool with_replay) {
  Checkpoint ck;
  SkillLearner& l = trainer.learner();
  putMeta(ck, l);
  ck.putInt("meta/actor_count", trainer.actorCount());
  LearnerConfig config = l.config();
  ConfigPut cw{ck, ""};
  config.visit(cw);
  LearnerStateRefs<float> s = l.state();
  const auto nets = netsOf(s);
  for (std::size_t i = 0; i < nets.size(); ++i) putNet(ck, kNets[i], *nets[i]);
  const auto adams = adamsOf(s);
  for (std::size_t i = 0; i < adams.size(); ++i) {
    const std::string p = std::string("adam/") + kAdams[i];
    ck.putVector(p + "/m", adams[i]->m(), true);
    ck.putVector(p + "/v", adams[i]->v(), true);
    ck.putInt(p + "/step", adams[i]->stepCount());
  }
  ck.putRng("rng/learner", s.rng);
  ck.putRng("rng/sample", trainer.sampleRng());
  ck.putRng("rng/q_sample", trainer.qSampleRng());
  for (int k = 0; k < trainer.actorCount(); ++k) {
    const std::string p = "actor/" + std::to_string(k);
    ck.putRng(p + "/rng", trainer.actorRng(k));
    ck.putInt(p + "/next_task", trainer.nextTask(k));
    ck.putVector(p + "/policy", trainer.actor(k).policyParams(), true);
    ck.putVector(p + "/embedding", trainer.actor(k).embeddingParams(), true);
  }
  ck.putInt("counters/updates", s.updates);
  ck.putInt("counters/skipped_updates", s.skipped_updates);
  ck.putInt("counters/env_steps", trainer.envSteps());
  ck.putInt("counters/episodes", trainer.episodes());
  if (with_replay) {
    std::ostringstream os;
    trainer.replay().save(os);
    ck.putBytes("replay", os.str());
  }
  return ck;
}

void saveTrainerCheckpoint(Trainer& trainer, const std::filesystem::path& path, bool with_replay) {
  makeTrainerCheckpoint(trainer, with_replay).write(path.string());
}

void restoreTrainer(Trainer& trainer, const Checkpoint& ck) {
  SkillLearner& l = trainer.learner();
  checkMeta(ck, l);
  ck.requireInt("meta/actor_count", trainer.actorCount(), "actor count",
                "deterministic mode has 1 actor, threaded mode actor.threads");
  LearnerStateRefs<float> s = l.state();
  const auto nets = netsOf(s);
  const auto adams = adamsOf(s);
  // decode and check everything first: the trainer changes only once nothing can fail
  std::vector<Eigen::VectorXf> params(nets.size());
  for (std::size_t i = 0; i < nets.size(); ++i) {
    checkNet(ck, kNets[i], *nets[i]);
    params[i] = ck.getVector<float>(std::string("net/") + kNets[i] + "/params");
    if (!params[i].allFinite()) refuse(ck, std::string(kNets[i]) + " parameters are not finite");
  }
  std::vector<Eigen::VectorXf> m(adams.size()), v(adams.size());
  std::vector<long> steps(adams.size());
  for (std::size_t i = 0; i < adams.size(); ++i) {
    const std::string p = std::string("adam/") + kAdams[i];
    const Eigen::Index n = nets[kAdamNet[i]]->paramCount();
    ck.requireShape(p + "/m", n, 1, std::string(kAdams[i]) + " Adam first moment size");
    ck.requireShape(p + "/v", n, 1, std::string(kAdams[i]) + " Adam second moment size");
    m[i] = ck.getVector<float>(p + "/m");
    v[i] = ck.getVector<float>(p + "/v");
    steps[i] = static_cast<long>(ck.getInt(p + "/step"));
  }
  Rng learner_rng, sample_rng, q_sample_rng = trainer.qSampleRng();
  ck.getRng("rng/learner", learner_rng);
  ck.getRng("rng/sample", sample_rng);
  // absent from checkpoints written before inference.recent_transitions, whose runs never drew from it
  if (ck.has("rng/q_sample")) ck.getRng("rng/q_sample", q_sample_rng);
  const int n_actors = trainer.actorCount();
  std::vector<Rng> actor_rngs(n_actors);
  std::vector<int> next_task(n_actors);
  std::vector<Eigen::VectorXf> actor_policy(n_actors), actor_embedding(n_actors);
  for (int k = 0; k < n_actors; ++k) {
    const std::string p = "actor/" + std::to_string(k);
    ck.getRng(p + "/rng", actor_rngs[k]);
    next_task[k] = static_cast<int>(ck.getInt(p + "/next_task"));
    if (next_task[k] < 0 || next_task[k] >= l.taskCount()) refuse(ck, p + "/next_task is out of range");
    ck.requireShape(p + "/policy", s.policy.paramCount(), 1, "actor " + std::to_string(k) + " policy snapshot size");
    ck.requireShape(p + "/embedding", s.embedding.paramCount(), 1,
                    "actor " + std::to_string(k) + " embedding snapshot size");
    actor_policy[k] = ck.getVector<float>(p + "/policy");
    actor_embedding[k] = ck.getVector<float>(p + "/embedding");
  }
  const std::int64_t updates = ck.getInt("counters/updates"), skipped = ck.getInt("counters/skipped_updates");
  const std::int64_t env_steps = ck.getInt("counters/env_steps"), episodes = ck.getInt("counters/episodes");
  if (ck.has("replay")) {  // strong guarantee of ReplayBuffer::load: the last step that may fail
    std::istringstream is(ck.getBytes("replay"));
    try {
      trainer.replay().load(is);
    } catch (const std::exception& e) {
      refuse(ck, std::string("replay: ") + e.what());
    }
  }
  for (std::size_t i = 0; i < nets.size(); ++i) nets[i]->params() = params[i];
  for (std::size_t i = 0; i < adams.size(); ++i) adams[i]->setState(m[i], v[i], steps[i]);
  s.rng = learner_rng;
  s.updates = updates;
  s.skipped_updates = skipped;
  trainer.sampleRng() = sample_rng;
  trainer.qSampleRng() = q_sample_rng;
  for (int k = 0; k < n_actors; ++k) {
    trainer.actorRng(k) = actor_rngs[k];
    trainer.setNextTask(k, next_task[k]);
    trainer.actor(k).setParams(actor_policy[k], actor_embedding[k]);
  }
  trainer.setCounters(env_steps, episodes);
}

void loadTrainerCheckpoint(Trainer& trainer, const std::filesystem::path& path) {
  restoreTrainer(trainer, Checkpoint::read(path.string()));
}

dynamics::EnvSpec checkpointSpec(const Checkpoint& ck) {
  if (!ck.has("meta/kind") || ck.getString("meta/kind") != "skillspace-trainer")
    refuse(ck, "not a learner checkpoint (no meta/kind = skillspace-trainer)");
  dynamics::EnvSpec spec;
  spec.name = ck.getString("meta/env_name");
  spec.observation_size = static_cast<int>(ck.getInt("meta/observation_size"));
  spec.action_size = static_cast<int>(ck.getInt("meta/action_size"));
  spec.task_count = static_cast<int>(ck.getInt("meta/task_count"));
  spec.horizon = static_cast<int>(ck.getInt("meta/horizon"));
  spec.control_period = ck.getVector<double>("meta/control_period")[0];
  spec.action_low = ck.getVector<double>("meta/action_low");
  spec.action_high = ck.getVector<double>("meta/action_high");
  return spec;
}

LearnerConfig checkpointConfig(const Checkpoint& ck) {
  LearnerConfig config;
  ConfigGet r{ck, ""};
  config.visit(r);
  try {
    config.validate();
  } catch (const std::invalid_argument& e) {
    refuse(ck, std::string("stored learner config is invalid: ") + e.what());
  }
  return config;
}

std::unique_ptr<SkillLearner> loadSkillLearner(const Checkpoint& ck) {
  const dynamics::EnvSpec spec = checkpointSpec(ck);
  const LearnerConfig config = checkpointConfig(ck);
  auto learner = std::make_unique<SkillLearner>(spec, config, 0);
  checkMeta(ck, *learner);
  LearnerStateRefs<float> s = learner->state();
  const auto nets = netsOf(s);
  for (std::size_t i = 0; i < nets.size(); ++i) {
    checkNet(ck, kNets[i], *nets[i]);
    nets[i]->params() = ck.getVector<float>(std::string("net/") + kNets[i] + "/params");
  }
  const auto adams = adamsOf(s);
  for (std::size_t i = 0; i < adams.size(); ++i) {
    const std::string p = std::string("adam/") + kAdams[i];
    const Eigen::VectorXf m = ck.getVector<float>(p + "/m"), v = ck.getVector<float>(p + "/v");
    if (m.size() == v.size() && m.size() == adams[i]->m().size())
      adams[i]->setState(m, v, static_cast<long>(ck.getInt(p + "/step")));
  }
  ck.getRng("rng/learner", s.rng);
  s.updates = ck.getInt("counters/updates");
  s.skipped_updates = ck.getInt("counters/skipped_updates");
  return learner;
}

std::unique_ptr<SkillLearner> loadSkillLearner(const std::filesystem::path& path) {
  return loadSkillLearner(Checkpoint::read(path.string()));
}

}  // namespace skillspace::agent
