// Fuzzes every decoder of the wire contract: the first byte picks the
// message kind, the rest is its protobuf payload, checked as the services do.
#include <cstddef>
#include <cstdint>

#include "messages.pb.h"
#include "services/envsim/rollout_codec.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 1) return 0;
  const uint8_t kind = data[0] % 5;
  const uint8_t* p = data + 1;
  const int n = static_cast<int>(size - 1);
  switch (kind) {
    case 0: {
      tag::msg::RolloutStep step;
      if (step.ParseFromArray(p, n)) {
        tag::envsim::StepRecord rec;
        (void)tag::envsim::DecodeStep(step, 2, 4, 40, 133, &rec);
        for (const auto& m : step.episodes()) (void)tag::envsim::DecodeEpisode(m);
      }
      break;
    }
    case 1: {
      tag::msg::Observations o;
      (void)o.ParseFromArray(p, n);
      break;
    }
    case 2: {
      tag::msg::Actions a;
      (void)a.ParseFromArray(p, n);
      break;
    }
    case 3: {
      tag::msg::Policy pol;
      (void)pol.ParseFromArray(p, n);
      break;
    }
    default: {
      tag::msg::Control c;
      (void)c.ParseFromArray(p, n);
      break;
    }
  }
  return 0;
}
