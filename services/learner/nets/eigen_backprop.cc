#include "services/learner/nets/eigen_backprop.h"

#include <dlfcn.h>

#include <Eigen/Core>
#include <algorithm>
#include <cmath>

#include "common/policy.h"

namespace tag::learn {

namespace {

using RowMat = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
using MapMat = Eigen::Map<RowMat>;
using ConstMapMat = Eigen::Map<const RowMat>;

// cblas_sgemm of whatever BLAS the process has loaded (LibTorch's OpenBLAS);
// looked up, not linked, as UseOneThread() looks up OpenBLAS's thread count.
using CblasSgemm = void (*)(int, int, int, int, int, int, float, const float*, int, const float*,
                            int, float, float*, int);
CblasSgemm FindSgemm() {
  static const CblasSgemm f = reinterpret_cast<CblasSgemm>(dlsym(RTLD_DEFAULT, "cblas_sgemm"));
  return f;
}
constexpr int kRowMajor = 101, kNoTrans = 111, kTrans = 112;

// C[m x n] = op(A) op(B) + beta C, all row-major; op(A) is m x k.
void Gemm(bool trans_a, bool trans_b, int m, int n, int k, const float* a, const float* b,
          float beta, float* c) {
  if (m == 0 || n == 0) return;
  if (CblasSgemm sgemm = FindSgemm()) {
    sgemm(kRowMajor, trans_a ? kTrans : kNoTrans, trans_b ? kTrans : kNoTrans, m, n, k, 1.0f, a,
          trans_a ? m : k, b, trans_b ? k : n, beta, c, n);
    return;
  }
  MapMat C(c, m, n);
  if (beta == 0.0f) C.setZero();
  else if (beta != 1.0f) C *= beta;
  if (trans_a && trans_b)
    C.noalias() += ConstMapMat(a, k, m).transpose() * ConstMapMat(b, n, k).transpose();
  else if (trans_a)
    C.noalias() += ConstMapMat(a, k, m).transpose() * ConstMapMat(b, k, n);
  else if (trans_b)
    C.noalias() += ConstMapMat(a, m, k) * ConstMapMat(b, n, k).transpose();
  else
    C.noalias() += ConstMapMat(a, m, k) * ConstMapMat(b, k, n);
}

float* Grow(std::vector<float>& v, size_t n) {
  if (v.size() < n) v.resize(n);
  return v.data();
}

// y[rows x out] = x W^T + b.
void DenseForward(const DenseParams& p, const float* x, int rows, float* y) {
  Gemm(false, true, rows, p.out, p.in, x, p.weight, 0.0f, y);
  if (p.bias)
    for (int r = 0; r < rows; ++r)
      for (int o = 0; o < p.out; ++o) y[static_cast<size_t>(r) * p.out + o] += p.bias[o];
}

// Adds dW += dy^T x and db += sum(dy); dx = dy W if wanted.
void DenseBackward(const DenseParams& p, const float* x, const float* dy, int rows, float* dx) {
  Gemm(true, false, p.out, p.in, rows, dy, x, 1.0f, p.weight_grad);
  if (p.bias_grad)
    for (int r = 0; r < rows; ++r)
      for (int o = 0; o < p.out; ++o) p.bias_grad[o] += dy[static_cast<size_t>(r) * p.out + o];
  if (dx) Gemm(false, false, rows, p.in, p.out, dy, p.weight, 0.0f, dx);
}

using ArrayMap = Eigen::Map<Eigen::ArrayXf>;
using ConstVecMap = Eigen::Map<const Eigen::VectorXf>;
using VecMap = Eigen::Map<Eigen::VectorXf>;

// Eigen's vectorised tanh (a rational approximation within a few float ulps
// of std::tanh, which here was a scalar libm call and 15 % of the update).
void Tanh(float* x, size_t n) {
  ArrayMap a(x, static_cast<Eigen::Index>(n));
  a = a.tanh();
}

// dx *= dtanh/dx, from tanh's output y.
void TanhBackward(const float* y, float* dx, size_t n) {
  for (size_t i = 0; i < n; ++i) dx[i] *= 1.0f - y[i] * y[i];
}

void Relu(float* x, size_t n) {
  for (size_t i = 0; i < n; ++i) x[i] = x[i] > 0.0f ? x[i] : 0.0f;
}
// dx *= (y > 0): ReLU's backward from its output, as LibTorch's.
void ReluBackward(const float* y, float* dx, size_t n) {
  // A select, not a branch: the compiler vectorises it (the signs are random,
  // and a mispredicted branch per element was a fifth of the critic's time).
  for (size_t i = 0; i < n; ++i) dx[i] = y[i] > 0.0f ? dx[i] : 0.0f;
}

// The Huber loss's mean and its gradient (clamp(v - t, -delta, delta) / rows).
double Huber(const float* value, const float* target, int rows, double delta, float* dvalue) {
  double loss = 0;
  const float d = static_cast<float>(delta);
  for (int i = 0; i < rows; ++i) {
    const float r = value[i] - target[i];
    const float a = std::fabs(r);
    loss += a <= d ? 0.5 * r * r : delta * (a - 0.5 * delta);
    dvalue[i] = std::clamp(r, -d, d) / static_cast<float>(rows);
  }
  return loss / rows;
}

// An MLP's forward pass: acts[l + 1] = act(acts[l] W_l^T + b_l), the last
// layer without the activation; returns the output (acts[L]).
enum class Activation { kTanh, kRelu };
const float* MlpForward(const std::vector<DenseParams>& layers, const float* x, int rows,
                        Activation act, BackpropWorkspace* ws) {
  const size_t L = layers.size();
  ws->acts.resize(L + 1);
  for (size_t l = 0; l < L; ++l) {
    const size_t n = static_cast<size_t>(rows) * layers[l].out;
    float* y = Grow(ws->acts[l + 1], n);
    DenseForward(layers[l], x, rows, y);
    if (l + 1 < L) act == Activation::kTanh ? Tanh(y, n) : Relu(y, n);
    x = y;
  }
  return ws->acts[L].data();
}

// Its backward from dy = dloss/doutput (overwritten on the way): adds every
// layer's gradients; the input's gradient is not needed.
void MlpBackward(const std::vector<DenseParams>& layers, const float* x, int rows, float* dy,
                 Activation act, BackpropWorkspace* ws) {
  for (size_t l = layers.size(); l-- > 0;) {
    const float* in = l == 0 ? x : ws->acts[l].data();
    const size_t n = static_cast<size_t>(rows) * layers[l].in;
    float* dx = l == 0 ? nullptr : Grow(l % 2 ? ws->c : ws->d, n);
    DenseBackward(layers[l], in, dy, rows, dx);
    if (l == 0) break;
    const float* y = ws->acts[l].data();  // the activation's output of layer l - 1
    if (act == Activation::kTanh) TanhBackward(y, dx, n);
    else ReluBackward(y, dx, n);
    dy = dx;
  }
}

}  // namespace

bool BackpropUsesBlas() { return FindSgemm() != nullptr; }

namespace {

// The PPO-clip loss with its entropy bonus on logits z [rows x A]; writes
// dloss/dz to dz.
ActorLossStats PpoLossGradient(const float* z, int rows, int A, const int64_t* actions,
                               const float* old_log_probs, const float* advantages, double clip,
                               double entropy_coef, float* dz, BackpropWorkspace* ws) {
  float* lp = Grow(ws->b, A);
  ActorLossStats st;
  const float inv_rows = 1.0f / static_cast<float>(rows);
  const float c = static_cast<float>(entropy_coef);
  for (int i = 0; i < rows; ++i) {
    const float* zi = z + static_cast<size_t>(i) * A;
    float m = zi[0];
    for (int j = 1; j < A; ++j) m = std::max(m, zi[j]);
    float s = 0;
    for (int j = 0; j < A; ++j) s += std::exp(zi[j] - m);
    const float lse = m + std::log(s);
    float h = 0;  // entropy of row i
    for (int j = 0; j < A; ++j) {
      lp[j] = zi[j] - lse;
      h -= std::exp(lp[j]) * lp[j];
    }
    const int a = static_cast<int>(actions[i]);
    const float ratio = std::exp(lp[a] - old_log_probs[i]);
    const float adv = advantages[i];
    const float s1 = ratio * adv;
    const float s2 = std::clamp(ratio, static_cast<float>(1.0 - clip), static_cast<float>(1.0 + clip)) * adv;
    // -mean(min(s1, s2)): the gradient flows through s1 when it is the
    // smaller or equal (inside the clip range both are the same value and
    // LibTorch's halves add up to this); through a clamped s2 it is zero.
    const float g = s1 <= s2 ? -adv * ratio * inv_rows : 0.0f;  // dloss / dlp[a]
    st.policy_loss -= std::min(s1, s2);
    st.entropy += h;
    st.approx_kl += old_log_probs[i] - lp[a];
    st.clip_fraction += std::fabs(ratio - 1.0f) > clip;
    float* dzi = dz + static_cast<size_t>(i) * A;
    for (int j = 0; j < A; ++j) {
      const float p = std::exp(lp[j]);
      // log-softmax backward of g at a, plus -c * dH/dz = c p (lp + H) / rows.
      dzi[j] = (j == a ? g : 0.0f) - p * g + c * p * (lp[j] + h) * inv_rows;
    }
  }
  st.policy_loss /= rows;
  st.entropy /= rows;
  st.approx_kl /= rows;
  st.clip_fraction /= rows;
  return st;
}

}  // namespace

ActorLossStats MlpActorPpoBackward(const std::vector<DenseParams>& layers, const float* obs,
                                   int rows, const int64_t* actions, const float* old_log_probs,
                                   const float* advantages, double clip, double entropy_coef,
                                   BackpropWorkspace* ws) {
  const float* z = MlpForward(layers, obs, rows, Activation::kTanh, ws);
  const int A = layers.back().out;
  float* dz = Grow(ws->a, static_cast<size_t>(rows) * A);
  const ActorLossStats st = PpoLossGradient(z, rows, A, actions, old_log_probs, advantages, clip,
                                            entropy_coef, dz, ws);
  MlpBackward(layers, obs, rows, dz, Activation::kTanh, ws);
  return st;
}

ActorLossStats AttentionActorPpoBackward(const std::vector<DenseParams>& layers, int slots,
                                         const float* obs, int rows, const int64_t* actions,
                                         const float* old_log_probs, const float* advantages,
                                         double clip, double entropy_coef, BackpropWorkspace* ws) {
  // Layout of an observation row (common/policy.h PolicyArch): the ego part
  // is its first kNeighbourOffset values and everything after the slots.
  constexpr int kOffset = PolicyArch::kNeighbourOffset, kSlotSize = PolicyArch::kNeighbourSize,
                kFeatures = PolicyArch::kNeighbourFeatures;
  const DenseParams &ego_enc = layers[0], &neigh_enc = layers[1], &w_q = layers[2],
                    &w_k = layers[3], &w_v = layers[4], &head = layers[5], &out = layers[6];
  const int B = rows, S = slots, H = ego_enc.out, d = w_q.out, A = out.out;
  const int ego_in = ego_enc.in, od = ego_in + kSlotSize * S, after = kOffset + kSlotSize * S;
  const size_t BS = static_cast<size_t>(B) * S, BH = static_cast<size_t>(B) * H;
  const float scale = 1.0f / std::sqrt(static_cast<float>(d));
  float* ego = Grow(ws->ego, static_cast<size_t>(B) * ego_in);
  float* nb = Grow(ws->nb, BS * kFeatures);
  float* present = Grow(ws->present, BS);
  for (int b = 0; b < B; ++b) {
    const float* o = obs + static_cast<size_t>(b) * od;
    float* e = ego + static_cast<size_t>(b) * ego_in;
    std::copy_n(o, kOffset, e);
    std::copy(o + after, o + od, e + kOffset);
    for (int s = 0; s < S; ++s) {
      const float* slot = o + kOffset + kSlotSize * s;
      std::copy_n(slot, kFeatures, nb + (static_cast<size_t>(b) * S + s) * kFeatures);
      present[static_cast<size_t>(b) * S + s] = slot[kFeatures] > 0.5f ? 1.0f : 0.0f;
    }
  }
  // Forward.  As in the TA-GAT critic, q . k_j = (W_k^T q) . h_j + q . b_k
  // and the constant q . b_k of a row cancels in the softmax; and
  // sum_j alpha_j (W_v h_j + b_v) = W_v hbar + b_v sum_j alpha_j, where the
  // alphas sum to 1, or to 0 in a row with no neighbour present.
  float* h_e = Grow(ws->h_k, BH);
  DenseForward(ego_enc, ego, B, h_e);
  Tanh(h_e, BH);
  float* h_j = Grow(ws->h_j, BS * H);
  DenseForward(neigh_enc, nb, static_cast<int>(BS), h_j);
  Tanh(h_j, BS * H);
  float* q = Grow(ws->q, static_cast<size_t>(B) * d);
  DenseForward(w_q, h_e, B, q);
  float* u = Grow(ws->u, BH);
  Gemm(false, false, B, H, d, q, w_k.weight, 0.0f, u);
  float* alpha = Grow(ws->alpha, BS);  // the softmax, before the mask's product
  float* alpha_sum = Grow(ws->alpha_sum, B);
  float* hbar = Grow(ws->hbar, BH);
  for (int b = 0; b < B; ++b) {
    float* e = alpha + static_cast<size_t>(b) * S;
    const float* pr = present + static_cast<size_t>(b) * S;
    const ConstMapMat Hj(h_j + static_cast<size_t>(b) * S * H, S, H);
    VecMap(e, S).noalias() = Hj * ConstVecMap(u + static_cast<size_t>(b) * H, H);
    float m = -INFINITY;
    for (int s = 0; s < S; ++s) {
      e[s] = pr[s] <= 0.5f ? -1e9f : e[s] * scale;
      m = std::max(m, e[s]);
    }
    float sum = 0;
    for (int s = 0; s < S; ++s) sum += (e[s] = std::exp(e[s] - m));
    float pooled = 0;
    for (int s = 0; s < S; ++s) pooled += (e[s] /= sum) * pr[s];
    alpha_sum[b] = pooled;
    // hbar = sum_s p_s present_s h_j_s.
    VecMap hb(hbar + static_cast<size_t>(b) * H, H);
    hb.setZero();
    for (int s = 0; s < S; ++s)
      if (pr[s] > 0.5f) hb.noalias() += e[s] * Hj.row(s).transpose();
  }
  float* fused = Grow(ws->fused, static_cast<size_t>(B) * 2 * H);
  float* c = Grow(ws->cbar, BH);
  Gemm(false, true, B, H, H, hbar, w_v.weight, 0.0f, c);
  for (int b = 0; b < B; ++b) {
    float* f = fused + static_cast<size_t>(b) * 2 * H;
    std::copy_n(h_e + static_cast<size_t>(b) * H, H, f);
    for (int i = 0; i < H; ++i)
      f[H + i] = c[static_cast<size_t>(b) * H + i] + (w_v.bias ? w_v.bias[i] * alpha_sum[b] : 0.0f);
  }
  float* z = Grow(ws->z, BH);
  DenseForward(head, fused, B, z);
  Tanh(z, BH);
  float* logits = Grow(ws->logits, static_cast<size_t>(B) * A);
  DenseForward(out, z, B, logits);

  // Backward, in reverse.
  float* dlogits = Grow(ws->a, static_cast<size_t>(B) * A);
  const ActorLossStats st = PpoLossGradient(logits, B, A, actions, old_log_probs, advantages,
                                            clip, entropy_coef, dlogits, ws);
  float* dz = Grow(ws->dz, BH);
  DenseBackward(out, z, dlogits, B, dz);
  TanhBackward(z, dz, BH);
  float* dfused = Grow(ws->dfused, static_cast<size_t>(B) * 2 * H);
  DenseBackward(head, fused, dz, B, dfused);
  float* dh_e = Grow(ws->dh_k, BH);
  float* dc = Grow(ws->dc, BH);
  for (int b = 0; b < B; ++b) {
    const float* f = dfused + static_cast<size_t>(b) * 2 * H;
    std::copy_n(f, H, dh_e + static_cast<size_t>(b) * H);
    std::copy_n(f + H, H, dc + static_cast<size_t>(b) * H);
  }
  // c = W_v hbar + b_v alpha_sum.
  Gemm(true, false, H, H, B, dc, hbar, 1.0f, w_v.weight_grad);
  if (w_v.bias_grad)
    for (int b = 0; b < B; ++b)
      for (int i = 0; i < H; ++i) w_v.bias_grad[i] += dc[static_cast<size_t>(b) * H + i] * alpha_sum[b];
  float* dhbar = Grow(ws->dhbar, BH);
  Gemm(false, false, B, H, H, dc, w_v.weight, 0.0f, dhbar);
  // dalpha_s = dhbar . h_j_s + dc . b_v; through the mask's product to the
  // softmax (dp_s = present_s dalpha_s), its backward, then 1 / sqrt(d).  The
  // term dc . b_v, the same for every present slot, cancels in the softmax's
  // backward (the present slots' p_s sum to 1), so it is left out.
  float* de = Grow(ws->de, BS);
  float* du = Grow(ws->du, BH);
  float* dh_j = Grow(ws->dh_j, BS * H);
  for (int b = 0; b < B; ++b) {
    const float* pr = present + static_cast<size_t>(b) * S;
    const float* p = alpha + static_cast<size_t>(b) * S;
    const ConstMapMat Hj(h_j + static_cast<size_t>(b) * S * H, S, H);
    const ConstVecMap dhbar_b(dhbar + static_cast<size_t>(b) * H, H);
    VecMap de_b(de + static_cast<size_t>(b) * S, S);
    de_b.noalias() = Hj * dhbar_b;
    float weighted = 0;  // sum_s p_s dp_s
    for (int s = 0; s < S; ++s) {
      de_b[s] *= pr[s];
      weighted += p[s] * de_b[s];
    }
    MapMat dHj(dh_j + static_cast<size_t>(b) * S * H, S, H);
    for (int s = 0; s < S; ++s) {
      // A masked score was filled: no gradient flows to it.
      de_b[s] = pr[s] <= 0.5f ? 0.0f : p[s] * (de_b[s] - weighted) * scale;
      // hbar's term (alpha_s = p_s present_s) and the score's (de_s u).
      dHj.row(s) = (p[s] * pr[s]) * dhbar_b.transpose() +
                   de_b[s] * ConstVecMap(u + static_cast<size_t>(b) * H, H).transpose();
    }
    VecMap(du + static_cast<size_t>(b) * H, H).noalias() = Hj.transpose() * de_b;
  }
  // u = q W_k: dW_k += q^T du, dq = du W_k^T; then q = W_q h_e + b_q.
  Gemm(true, false, d, H, B, q, du, 1.0f, w_k.weight_grad);
  float* dq = Grow(ws->dq, static_cast<size_t>(B) * d);
  Gemm(false, true, B, d, H, du, w_k.weight, 0.0f, dq);
  float* tmp = Grow(ws->dhbar, BH);  // dhbar is no longer needed
  DenseBackward(w_q, h_e, dq, B, tmp);
  for (size_t i = 0; i < BH; ++i) dh_e[i] += tmp[i];
  TanhBackward(h_e, dh_e, BH);
  TanhBackward(h_j, dh_j, BS * H);
  DenseBackward(ego_enc, ego, dh_e, B, nullptr);
  DenseBackward(neigh_enc, nb, dh_j, static_cast<int>(BS), nullptr);
  return st;
}

CriticLossStats TagCriticHuberBackward(const TagCriticParams& p, const float* ego,
                                       const float* neighbours, const float* mask, int rows,
                                       int slots, const float* target, double delta,
                                       BackpropWorkspace* ws) {
  const int B = rows, S = slots, D = p.ego_enc.out, d = p.w_q.out;
  const size_t BS = static_cast<size_t>(B) * S, BD = static_cast<size_t>(B) * D;
  const float scale = d > 0 ? 1.0f / std::sqrt(static_cast<float>(d)) : 0.0f;
  // The module computes k_j = W_k h_j and v_j = W_v h_j + b_v for every slot.
  // By associativity the same values come from per-sample products:
  //   q . k_j = (W_k^T q) . h_j = u . h_j
  //   sum_j alpha_j v_j = W_v (sum_j alpha_j h_j) + b_v   (the alphas sum to 1)
  // which cost B instead of B x S rows of W_k and W_v: 40 % of the critic's
  // multiply-adds.  Only the rounding differs.
  float* h_k = Grow(ws->h_k, BD);
  DenseForward(p.ego_enc, ego, B, h_k);
  Relu(h_k, BD);
  float* h_j = Grow(ws->h_j, BS * D);
  DenseForward(p.neigh_enc, neighbours, static_cast<int>(BS), h_j);
  Relu(h_j, BS * D);
  // With mean_pool the weights are the mask over the number present (no
  // query or key: W_Q and W_K are absent, d is 0).
  const bool mean = p.mean_pool;
  float* q = mean ? nullptr : Grow(ws->q, static_cast<size_t>(B) * d);
  float* u = mean ? nullptr : Grow(ws->u, BD);  // u = q W_k: [B x d] [d x D]
  if (!mean) {
    DenseForward(p.w_q, h_k, B, q);
    Gemm(false, false, B, D, d, q, p.w_k.weight, 0.0f, u);
  }
  float* alpha = Grow(ws->alpha, BS);
  float* hbar = Grow(ws->hbar, BD);
  CriticLossStats st;
  for (int b = 0; b < B; ++b) {
    float* e = alpha + static_cast<size_t>(b) * S;
    const ConstMapMat H(h_j + static_cast<size_t>(b) * S * D, S, D);
    if (mean) {
      int n = 0;
      for (int s = 0; s < S; ++s) n += mask[static_cast<size_t>(b) * S + s] > 0.5f;
      for (int s = 0; s < S; ++s)
        e[s] = mask[static_cast<size_t>(b) * S + s] > 0.5f ? 1.0f / static_cast<float>(n) : 0.0f;
    } else {
      VecMap(e, S).noalias() = H * ConstVecMap(u + static_cast<size_t>(b) * D, D);
      float m = -INFINITY;
      for (int s = 0; s < S; ++s) {
        // A large negative rather than -inf keeps an all-masked row finite.
        e[s] = mask[static_cast<size_t>(b) * S + s] <= 0.5f ? -1e9f : e[s] * scale;
        m = std::max(m, e[s]);
      }
      float sum = 0;
      for (int s = 0; s < S; ++s) sum += (e[s] = std::exp(e[s] - m));
      for (int s = 0; s < S; ++s) e[s] /= sum;
    }
    double ent = 0;
    int present = 0;
    for (int s = 0; s < S; ++s) {
      if (e[s] > 0) ent -= e[s] * std::log(std::max(e[s], 1e-12f));
      present += mask[static_cast<size_t>(b) * S + s] > 0.5f;
    }
    st.attention_entropy += ent;
    st.present_neighbours += present;
    VecMap(hbar + static_cast<size_t>(b) * D, D).noalias() = H.transpose() * ConstVecMap(e, S);
  }
  st.attention_entropy /= B;
  st.present_neighbours /= B;
  const int F = p.ego_skip ? 2 * D : D, c_off = p.ego_skip ? D : 0;
  float* c = Grow(ws->cbar, BD);
  DenseForward(p.w_v, hbar, B, c);
  float* fused = Grow(ws->fused, static_cast<size_t>(B) * F);
  float* self = p.ego_skip ? Grow(ws->self, BD) : nullptr;
  if (self) DenseForward(p.w_self, h_k, B, self);
  for (int b = 0; b < B; ++b) {
    if (self) std::copy_n(self + static_cast<size_t>(b) * D, D, fused + static_cast<size_t>(b) * F);
    std::copy_n(c + static_cast<size_t>(b) * D, D, fused + static_cast<size_t>(b) * F + c_off);
  }
  float* g = Grow(ws->g, BD);
  DenseForward(p.head1, fused, B, g);
  Relu(g, BD);
  float* value = Grow(ws->value, B);
  DenseForward(p.head2, g, B, value);

  // Backward, in reverse.
  float* dvalue = Grow(ws->dvalue, B);
  st.value_loss = Huber(value, target, B, delta, dvalue);
  float* dg = Grow(ws->dg, BD);
  DenseBackward(p.head2, g, dvalue, B, dg);
  ReluBackward(g, dg, BD);
  float* dfused = Grow(ws->dfused, static_cast<size_t>(B) * F);
  DenseBackward(p.head1, fused, dg, B, dfused);
  float* dh_k = Grow(ws->dh_k, BD);
  float* dc = Grow(ws->dc, BD);
  float* dself = p.ego_skip ? Grow(ws->dself, BD) : nullptr;
  for (int b = 0; b < B; ++b) {
    if (dself) std::copy_n(dfused + static_cast<size_t>(b) * F, D, dself + static_cast<size_t>(b) * D);
    std::copy_n(dfused + static_cast<size_t>(b) * F + c_off, D, dc + static_cast<size_t>(b) * D);
  }
  if (dself) DenseBackward(p.w_self, h_k, dself, B, dh_k);
  else std::fill(dh_k, dh_k + BD, 0.0f);
  float* dhbar = Grow(ws->dhbar, BD);
  DenseBackward(p.w_v, hbar, dc, B, dhbar);
  float* dh_j = Grow(ws->dh_j, BS * D);
  if (mean) {  // fixed weights: dh_j_s = alpha_s dhbar, and nothing to a score
    for (int b = 0; b < B; ++b)
      MapMat(dh_j + static_cast<size_t>(b) * S * D, S, D).noalias() =
          ConstVecMap(alpha + static_cast<size_t>(b) * S, S) *
          ConstVecMap(dhbar + static_cast<size_t>(b) * D, D).transpose();
    ReluBackward(h_k, dh_k, BD);
    ReluBackward(h_j, dh_j, BS * D);
    DenseBackward(p.ego_enc, ego, dh_k, B, nullptr);
    DenseBackward(p.neigh_enc, neighbours, dh_j, static_cast<int>(BS), nullptr);
    return st;
  }
  // dalpha_s = dc . v_s = dhbar . h_j_s + dc . b_v; then the softmax's
  // backward (a masked score was filled: no gradient), times 1 / sqrt(d).
  float* de = Grow(ws->de, BS);
  float* du = Grow(ws->du, BD);
  for (int b = 0; b < B; ++b) {
    const ConstMapMat H(h_j + static_cast<size_t>(b) * S * D, S, D);
    const ConstVecMap dhbar_b(dhbar + static_cast<size_t>(b) * D, D);
    const ConstVecMap alpha_b(alpha + static_cast<size_t>(b) * S, S);
    const float bias_term = p.w_v.bias ? ConstVecMap(dc + static_cast<size_t>(b) * D, D)
                                             .dot(ConstVecMap(p.w_v.bias, D))
                                       : 0.0f;
    VecMap de_b(de + static_cast<size_t>(b) * S, S);
    de_b.noalias() = H * dhbar_b;  // dalpha, less the bias term
    de_b.array() += bias_term;
    const float weighted = alpha_b.dot(de_b);  // sum_s alpha_s dalpha_s
    for (int s = 0; s < S; ++s) {
      const size_t bs = static_cast<size_t>(b) * S + s;
      de[bs] = mask[bs] <= 0.5f ? 0.0f : alpha[bs] * (de[bs] - weighted) * scale;
    }
    // score_s = u . h_j_s: du = sum_s de_s h_j_s; dh_j_s = alpha_s dhbar + de_s u.
    VecMap(du + static_cast<size_t>(b) * D, D).noalias() = H.transpose() * de_b;
    MapMat(dh_j + static_cast<size_t>(b) * S * D, S, D).noalias() =
        alpha_b * dhbar_b.transpose() +
        de_b * ConstVecMap(u + static_cast<size_t>(b) * D, D).transpose();
  }
  // u = q W_k: dW_k += q^T du, dq = du W_k^T; then q = W_q h_k.
  Gemm(true, false, d, D, B, q, du, 1.0f, p.w_k.weight_grad);
  float* dq = Grow(ws->dq, static_cast<size_t>(B) * d);
  Gemm(false, true, B, d, D, du, p.w_k.weight, 0.0f, dq);
  float* tmp = Grow(ws->dhbar, BD);  // dhbar is no longer needed
  DenseBackward(p.w_q, h_k, dq, B, tmp);
  for (size_t i = 0; i < BD; ++i) dh_k[i] += tmp[i];
  ReluBackward(h_k, dh_k, BD);
  ReluBackward(h_j, dh_j, BS * D);
  DenseBackward(p.ego_enc, ego, dh_k, B, nullptr);
  DenseBackward(p.neigh_enc, neighbours, dh_j, static_cast<int>(BS), nullptr);
  return st;
}

CriticLossStats MlpCriticHuberBackward(const std::vector<DenseParams>& layers, const float* flat,
                                       int rows, const float* target, double delta,
                                       BackpropWorkspace* ws) {
  const float* value = MlpForward(layers, flat, rows, Activation::kRelu, ws);
  CriticLossStats st;
  float* dvalue = Grow(ws->a, rows);
  st.value_loss = Huber(value, target, rows, delta, dvalue);
  MlpBackward(layers, flat, rows, dvalue, Activation::kRelu, ws);
  return st;
}

}  // namespace tag::learn
