// Fuzzes the policy weight blob decoder (what actors accept off the wire).
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "common/policy.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const tag::PolicyArch arch{{4, 3, 2}};  // small, so valid seeds stay small
  auto w = tag::DecodePolicyBlob(
      std::string_view(reinterpret_cast<const char*>(data), size), arch);
  if (w.ok()) {
    tag::ActorPolicy p(*w);
    const float obs[4] = {0.1f, -0.2f, 0.3f, 0.4f};
    float lp[2];
    p.LogProbs(obs, lp);
    if (tag::EncodePolicyBlob(*w) != std::string_view(reinterpret_cast<const char*>(data), size))
      __builtin_trap();  // a blob that decodes must encode back to itself
  }
  return 0;
}
