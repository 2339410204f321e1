// The flags both training front ends take (`tag_learn train`, in-process,
// and `learner`, the DDS service), and their reading into the settings of a
// run: the simulator's YAML and --set overrides, MAPPO's --ppo and QMIX's
// --qmix keys.  Bad input is a TrainingFlagsError naming what is wrong; both
// commands then exit with status 2.
#ifndef SERVICES_LEARNER_TOOLS_TRAINING_FLAGS_H_
#define SERVICES_LEARNER_TOOLS_TRAINING_FLAGS_H_

#include <CLI/CLI.hpp>
#include <cstdint>
#include <string>
#include <vector>

#include "common/status.h"
#include "services/envsim/env/sim_config.h"
#include "services/learner/mappo/mappo_config.h"
#include "services/learner/qmix/qmix_config.h"

namespace tag::learn {

struct TrainingFlags {
  std::string method = "tag-mappo";  // tag-mappo, mlp-mappo or qmix
  std::string scenario;              // empty: the config file's, else urban
  std::string config_path;
  // The learner's settings preset (deploy/configs/learner/presets.yaml):
  // tuned (the default) or table2 (the paper's Table II, the built-in defaults).
  std::string preset = "tuned";
  std::vector<std::string> sim_overrides, ppo_overrides, qmix_overrides;
  int episodes = 5000;
  uint64_t seed = 0;
  std::string run_dir;
  int checkpoint_every = 10;  // updates
};

// Adds --method, --scenario, --config, --set, --preset, --ppo, --qmix,
// --episodes, --seed, --run-dir and --checkpoint-every to `app`, bound to `flags`.
void AddTrainingFlags(CLI::App* app, TrainingFlags* flags);

struct TrainingSettings {
  envsim::SimConfig sim;
  PpoConfig ppo;
  QmixConfig qmix;
};

// The settings the flags ask for, or the first error (a bad simulator key,
// --ppo for QMIX, an unknown preset, ...): the built-in defaults, then the
// preset's keys for the method, then --ppo / --qmix.
StatusOr<TrainingSettings> ReadTrainingFlags(const TrainingFlags& flags);

// The preset's settings of `method` as key=value strings (for --ppo or
// --qmix), from the compiled-in presets file; error naming the presets.
StatusOr<std::vector<std::string>> PresetSettings(const std::string& preset,
                                                  const std::string& method);

// The exit status of a command refused for bad input (a flag, a config).
inline constexpr int kBadInputExit = 2;

}  // namespace tag::learn

#endif  // SERVICES_LEARNER_TOOLS_TRAINING_FLAGS_H_
