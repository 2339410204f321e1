#include "services/learner/tools/training_flags.h"

#include <yaml-cpp/yaml.h>

namespace tag::learn {

extern const char kPresetsYaml[];  // deploy/configs/learner/presets.yaml, compiled in

StatusOr<std::vector<std::string>> PresetSettings(const std::string& preset,
                                                  const std::string& method) {
  const YAML::Node all = YAML::Load(kPresetsYaml);
  if (!all[preset]) {
    std::string names;
    for (const auto& kv : all) names += (names.empty() ? "" : ", ") + kv.first.as<std::string>();
    return Status::Error("unknown preset '" + preset + "' (the presets: " + names + ")");
  }
  const YAML::Node of = all[preset][method];
  if (!of) return Status::Error("preset '" + preset + "' has no settings for " + method);
  std::vector<std::string> out;
  for (const auto& kv : of) out.push_back(kv.first.as<std::string>() + "=" + kv.second.as<std::string>());
  return out;
}

void AddTrainingFlags(CLI::App* app, TrainingFlags* f) {
  app->add_option("--method", f->method, "tag-mappo, mlp-mappo or qmix")
      ->check(CLI::IsMember({"tag-mappo", "mlp-mappo", "qmix"}));
  app->add_option("--scenario", f->scenario, "urban, suburban or rural")
      ->check(CLI::IsMember(envsim::ScenarioNames()));
  app->add_option("--config", f->config_path, "simulator YAML config");
  app->add_option("--set", f->sim_overrides, "simulator override key=value (repeatable)");
  app->add_option("--preset", f->preset,
                  "learner settings: tuned (the default) or table2 (the paper's Table II); "
                  "deploy/configs/learner/presets.yaml");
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
  StatusOr<std::vector<std::string>> preset = PresetSettings(f.preset, f.method);
  if (!preset.ok()) return Status::Error("--preset: " + preset.status().message());
  ConfigSchema ppo = PpoConfigSchema(out.ppo);
  ConfigSchema qmix = QmixConfigSchema(out.qmix);
  for (const std::string& o : *preset)
    if (Status s = (f.method == "qmix" ? qmix : ppo).Override(o); !s.ok())
      return Status::Error("--preset " + f.preset + ": " + s.message());
  for (const std::string& o : f.ppo_overrides)
    if (Status s = ppo.Override(o); !s.ok()) return Status::Error("--ppo: " + s.message());
  for (const std::string& o : f.qmix_overrides)
    if (Status s = qmix.Override(o); !s.ok()) return Status::Error("--qmix: " + s.message());
  if (f.method == "qmix" && !f.ppo_overrides.empty())
    return Status::Error("--ppo is for the MAPPO methods, not qmix");
  if (f.method != "qmix" && !f.qmix_overrides.empty())
    return Status::Error("--qmix is for method qmix, not " + f.method);
  return out;
}

}  // namespace tag::learn
