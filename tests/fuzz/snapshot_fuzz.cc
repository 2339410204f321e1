// Fuzzes the snapshot reader of `envsim evaluate` (JSON from users).
#include <cstddef>
#include <cstdint>

#include "services/envsim/env/snapshot.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const auto j = nlohmann::json::parse(data, data + size, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded()) return 0;
  static const tag::envsim::SimConfig cfg = *tag::envsim::ScenarioPreset("urban");
  auto snap = tag::envsim::ParseSnapshot(j, cfg);
  if (snap.ok() && snap->users_m.size() <= 2000 && snap->uavs.size() <= 64)
    (void)tag::envsim::EvaluateSnapshot(*snap, cfg);
  return 0;
}
