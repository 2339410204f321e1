// The two hot loops of ChannelModel, over all users of one node.  They live
// in their own translation unit, compiled with -ffast-math so that GCC
// vectorises exp/asin/log through glibc's libmvec (8 doubles per call on
// AVX-512, 4 on AVX2, 2 on plain x86-64; target_clones picks at load time).
// libmvec is accurate to 4 ulp, far inside the 1e-6 the spec checks allow;
// the variants round differently, so results are reproducible per vector
// level, not across them.  Nothing in this unit tests for NaN or infinity.
#ifndef SERVICES_ENVSIM_MODEL_CHANNEL_KERNEL_H_
#define SERVICES_ENVSIM_MODEL_CHANNEL_KERNEL_H_

#include <cstdint>

namespace tag::envsim::kernel {

struct GbsLink {
  double x_m, y_m, z_m;
  double rx_at_d0_mw;  // 10^((P_tx + G - PL(d0)) / 10) * d0^kappa
  double half_kappa;   // kappa / 2: d^-kappa = exp(-kappa/2 * ln d^2)
};

struct UavLink {
  double x_m, y_m, z_m;
  double los_a, los_b, eta_los_db, eta_nlos_db;
  double tx_dbm, main_gain_dbi, side_gain_dbi, half_beamwidth_deg;
  double fspl_lin_at_1m;  // (c / (4 pi f))^2
};

// out[m] = received power (mW) of user m; `shadow_gain[m]` = 10^(-chi_m/10).
void GbsReceivedPowerMw(const GbsLink& link, const double* ux, const double* uy,
                        const double* shadow_gain, int m_count, double* out);
void UavReceivedPowerMw(const UavLink& link, const double* ux, const double* uy, int m_count,
                        double* out);

// Max-RSSI association over the active nodes (strict '>' keeps the lowest
// index on ties) and SINR with every other active node interfering, summed
// explicitly (no cancellation).  rx is column-major M x K (node-major).
// `scratch` holds 2 * m_count doubles.
void AssociateMaxRssi(const double* rx, int m_count, int k_count, const unsigned char* active,
                      double noise_mw, int* serving, double* sinr, double* scratch);

// rate[m] = B / load[serving[m]] * log2(1 + sinr[m]).
void ShannonRates(const double* sinr, const int* serving, const int* load, double bandwidth_hz,
                  int m_count, double* rate);

// n standard normal draws by the Box-Muller transform, from 64-bit words
// `bits` (n rounded up to even words are read).
void BoxMuller(const uint64_t* bits, int n, double* out);

}  // namespace tag::envsim::kernel

#endif  // SERVICES_ENVSIM_MODEL_CHANNEL_KERNEL_H_
