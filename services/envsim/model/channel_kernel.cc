// Compiled with -ffast-math (see channel_kernel.h and CMakeLists.txt).
#include "services/envsim/model/channel_kernel.h"

#include <cmath>

#include "services/envsim/model/vector_clones.h"

namespace tag::envsim::kernel {

namespace {
constexpr double kRadToDeg = 57.295779513082320876798154814105;  // 180 / pi
constexpr double kLn10Over10 = 0.23025850929940456840179914546844;  // ln(10) / 10
}  // namespace

TAG_VECTOR_CLONES
void GbsReceivedPowerMw(const GbsLink& g, const double* ux, const double* uy,
                        const double* shadow_gain, int m_count, double* out) {
  // P_rx = P_tx + G - PL(d0) - 10 kappa log10(d / d0) - chi, in linear form.
#pragma omp simd
  for (int m = 0; m < m_count; ++m) {
    const double dx = ux[m] - g.x_m, dy = uy[m] - g.y_m;
    const double d2 = dx * dx + dy * dy + g.z_m * g.z_m;
    out[m] = g.rx_at_d0_mw * shadow_gain[m] * std::exp(-g.half_kappa * std::log(d2));
  }
}

TAG_VECTOR_CLONES
void UavReceivedPowerMw(const UavLink& u, const double* ux, const double* uy, int m_count,
                        double* out) {
  // P_rx = P_tx + G(phi) - [P_LoS eta_LoS + (1 - P_LoS) eta_NLoS] - FSPL(d),
  // FSPL in linear form (c / 4 pi f)^2 / d^2; theta = asin(z / d) in degrees.
#pragma omp simd
  for (int m = 0; m < m_count; ++m) {
    const double dx = ux[m] - u.x_m, dy = uy[m] - u.y_m;
    const double d2 = dx * dx + dy * dy + u.z_m * u.z_m;
    const double d = std::sqrt(d2);
    const double theta_deg = kRadToDeg * std::asin(u.z_m / d);
    const double p_los = 1.0 / (1.0 + u.los_a * std::exp(-u.los_b * (theta_deg - u.los_a)));
    const double excess_db = p_los * u.eta_los_db + (1.0 - p_los) * u.eta_nlos_db;
    const double gain_dbi =
        (90.0 - theta_deg) <= u.half_beamwidth_deg ? u.main_gain_dbi : u.side_gain_dbi;
    out[m] = std::exp(kLn10Over10 * (u.tx_dbm + gain_dbi - excess_db)) * (u.fspl_lin_at_1m / d2);
  }
}

TAG_VECTOR_CLONES
void AssociateMaxRssi(const double* rx, int m_count, int k_count, const unsigned char* active,
                      double noise_mw, int* serving, double* sinr, double* scratch) {
  double* best_mw = scratch;
  double* interference_mw = scratch + m_count;
#pragma omp simd
  for (int m = 0; m < m_count; ++m) {
    best_mw[m] = rx[m];
    serving[m] = 0;
    interference_mw[m] = 0.0;
  }
  for (int k = 1; k < k_count; ++k) {
    if (!active[k]) continue;
    const double* col = rx + static_cast<long>(k) * m_count;
#pragma omp simd
    for (int m = 0; m < m_count; ++m) {
      const bool better = col[m] > best_mw[m];
      best_mw[m] = better ? col[m] : best_mw[m];
      serving[m] = better ? k : serving[m];
    }
  }
  for (int k = 0; k < k_count; ++k) {
    if (!active[k]) continue;
    const double* col = rx + static_cast<long>(k) * m_count;
#pragma omp simd
    for (int m = 0; m < m_count; ++m) interference_mw[m] += serving[m] != k ? col[m] : 0.0;
  }
#pragma omp simd
  for (int m = 0; m < m_count; ++m) sinr[m] = best_mw[m] / (noise_mw + interference_mw[m]);
}

TAG_VECTOR_CLONES
void ShannonRates(const double* sinr, const int* serving, const int* load, double bandwidth_hz,
                  int m_count, double* rate) {
#pragma omp simd
  for (int m = 0; m < m_count; ++m)
    rate[m] = bandwidth_hz / load[serving[m]] * std::log2(1.0 + sinr[m]);
}

TAG_VECTOR_CLONES
void BoxMuller(const uint64_t* bits, int n, double* out) {
  constexpr double kTwoPi = 6.283185307179586476925286766559;
  constexpr double k2Pow53 = 1.0 / 9007199254740992.0;  // 2^-53
  constexpr int kChunk = 64;
  double radius[kChunk], angle[kChunk];
  const int pairs = (n + 1) / 2;
  for (int begin = 0; begin < pairs; begin += kChunk) {
    const int len = pairs - begin < kChunk ? pairs - begin : kChunk;
    const uint64_t* b = bits + 2 * begin;
    double* o = out + 2 * begin;
#pragma omp simd
    for (int i = 0; i < len; ++i) {
      // u1 in (0, 1] so log(u1) is finite; u2 in [0, 1).
      const double u1 = (static_cast<double>(b[2 * i] >> 11) + 1.0) * k2Pow53;
      radius[i] = std::sqrt(-2.0 * std::log(u1));
      angle[i] = kTwoPi * static_cast<double>(b[2 * i + 1] >> 11) * k2Pow53;
    }
    // cos and sin in separate loops: GCC would fuse them into a scalar sincos.
#pragma omp simd
    for (int i = 0; i < len; ++i) o[2 * i] = radius[i] * std::cos(angle[i]);
#pragma omp simd
    for (int i = 0; i < len; ++i) o[2 * i + 1] = radius[i] * std::sin(angle[i]);
  }
}

}  // namespace tag::envsim::kernel
