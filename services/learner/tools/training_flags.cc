#include "services/learner/tools/training_flags.h"

namespace tag::learn {

void AddTrainingFlags(CLI::App* app, TrainingFlags* f) {
  app->add_option("--method", f->method, "tag-mappo, mlp-mappo or qmix")
      ->check(CLI::IsMember({"tag-mappo", "mlp-mappo", "qmix"}));
  app->add_option("--scenario", f->scenario, "urban, suburban or rural")
      ->check(CLI::IsMember(envsim::ScenarioNames()));
  app->add_option("--config", f->config_path, "simulator YAML config");
  app->add_option("--set", f->sim_overrides, "simulator override key=value (repeatable)");
  app->add_option("--ppo", f->ppo_overrides, "MAPPO override key=value (repeatable)");
  app->add_option("--qmix", f->qmix_overrides, "QMIX override key=value (repeatable)");
  app->add_option("--episodes", f->episodes, "episodes to train")->check(CLI::Range(1, 1000000000));
  app->add_option("--seed", f->seed, "run seed");
  app->add_option("--run-dir", f->run_dir, "run folder (an existing one is resumed)");
  app->add_option("--checkpoint-every", f->checkpoint_every, "updates between checkpoints")
      ->check(CLI::Range(1, 1000000000));
}

StatusOr<TrainingSettings> ReadTrainingFlags(const TrainingFlags& f) {
  TrainingSettings out;
  StatusOr<envsim::SimConfig> sim = envsim::LoadSimConfig(f.config_path, f.sim_overrides, f.scenario);
  if (!sim.ok()) return sim.status();
  out.sim = *sim;
  ConfigSchema ppo = PpoConfigSchema(out.ppo);
  for (const std::string& o : f.ppo_overrides)
    if (Status s = ppo.Override(o); !s.ok()) return Status::Error("--ppo: " + s.message());
  ConfigSchema qmix = QmixConfigSchema(out.qmix);
  for (const std::string& o : f.qmix_overrides)
    if (Status s = qmix.Override(o); !s.ok()) return Status::Error("--qmix: " + s.message());
  if (f.method == "qmix" && !f.ppo_overrides.empty())
    return Status::Error("--ppo is for the MAPPO methods, not qmix");
  if (f.method != "qmix" && !f.qmix_overrides.empty())
    return Status::Error("--qmix is for method qmix, not " + f.method);
  return out;
}

}  // namespace tag::learn
