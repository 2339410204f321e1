#include "services/learner/mappo/gae.h"

namespace tag::learn {

void ComputeGae(int T, int E, int K, const float* rewards, const float* values,
                const uint8_t* alive, float gamma, float lambda, float* adv, float* ret) {
  for (int e = 0; e < E; ++e) {
    for (int k = 0; k < K; ++k) {
      float next_adv = 0.0f;
      for (int t = T - 1; t >= 0; --t) {
        const int i = (t * E + e) * K + k;
        if (!alive[i]) {
          adv[i] = 0.0f;
          ret[i] = 0.0f;
          next_adv = 0.0f;
          continue;
        }
        const int n = ((t + 1) * E + e) * K;  // row t + 1 of this env
        float next_value;
        if (alive[n + k]) {
          next_value = values[n + k];
        } else {  // k failed at t + 1: the survivors' mean estimate
          float sum = 0.0f;
          int count = 0;
          for (int j = 0; j < K; ++j)
            if (alive[n + j]) {
              sum += values[n + j];
              ++count;
            }
          next_value = count ? sum / count : 0.0f;
          next_adv = 0.0f;  // the agent's own chain ends here
        }
        const float delta = rewards[t * E + e] + gamma * next_value - values[i];
        adv[i] = delta + gamma * lambda * next_adv;
        ret[i] = adv[i] + values[i];
        next_adv = adv[i];
      }
    }
  }
}

}  // namespace tag::learn
