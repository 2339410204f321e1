// Fuzzes the YAML config loader (files from users).
#include <yaml-cpp/yaml.h>

#include <cstddef>
#include <cstdint>
#include <string>

#include "services/envsim/env/sim_config.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  YAML::Node root;
  try {
    root = YAML::Load(std::string(reinterpret_cast<const char*>(data), size));
  } catch (const YAML::Exception&) {
    return 0;  // not YAML: LoadSimConfig reports it by name
  }
  tag::envsim::SimConfig cfg;
  tag::ConfigSchema schema = tag::envsim::SimConfigSchema(cfg);
  if (schema.ApplyYaml(root).ok()) (void)tag::envsim::ValidateSimConfig(cfg);
  return 0;
}
