#include "common/policy.h"

#include <cmath>
#include <cstdlib>
#include <cstring>

namespace tag {

namespace {

constexpr char kMagic[4] = {'T', 'A', 'G', 'W'};
constexpr uint32_t kFormat = 1;

uint64_t Fnv1a(const void* data, size_t n, uint64_t h = 1469598103934665603ULL) {
  const auto* p = static_cast<const unsigned char*>(data);
  for (size_t i = 0; i < n; ++i) {
    h ^= p[i];
    h *= 1099511628211ULL;
  }
  return h;
}

template <typename T>
void Put(std::string& out, T v) {
  out.append(reinterpret_cast<const char*>(&v), sizeof(T));
}

class Reader {
 public:
  explicit Reader(std::string_view b) : b_(b) {}
  template <typename T>
  bool Get(T* v) {
    if (pos_ + sizeof(T) > b_.size()) return false;
    std::memcpy(v, b_.data() + pos_, sizeof(T));
    pos_ += sizeof(T);
    return true;
  }
  bool GetFloats(float* out, size_t n) {
    if (pos_ + n * sizeof(float) > b_.size()) return false;
    std::memcpy(out, b_.data() + pos_, n * sizeof(float));
    pos_ += n * sizeof(float);
    return true;
  }
  size_t pos() const { return pos_; }

 private:
  std::string_view b_;
  size_t pos_ = 0;
};

}  // namespace

std::string MlpArch::Name() const {
  std::string s = "mlp-tanh:";
  for (size_t i = 0; i < dims.size(); ++i) {
    if (i) s += '-';
    s += std::to_string(dims[i]);
  }
  return s;
}

uint64_t MlpArch::Fingerprint() const {
  const std::string n = Name();
  return Fnv1a(n.data(), n.size());
}

std::string EncodePolicyBlob(const PolicyWeights& w) {
  std::string out;
  out.append(kMagic, 4);
  Put<uint32_t>(out, kFormat);
  Put<uint64_t>(out, w.version);
  Put<uint64_t>(out, w.arch.Fingerprint());
  Put<uint32_t>(out, static_cast<uint32_t>(w.weight.size()));
  for (size_t l = 0; l < w.weight.size(); ++l) {
    const Eigen::MatrixXf& m = w.weight[l];
    Put<uint32_t>(out, static_cast<uint32_t>(m.rows()));
    Put<uint32_t>(out, static_cast<uint32_t>(m.cols()));
    const Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> rm = m;
    out.append(reinterpret_cast<const char*>(rm.data()), rm.size() * sizeof(float));
    out.append(reinterpret_cast<const char*>(w.bias[l].data()), w.bias[l].size() * sizeof(float));
  }
  Put<uint64_t>(out, Fnv1a(out.data(), out.size()));
  return out;
}

StatusOr<PolicyWeights> DecodePolicyBlob(std::string_view bytes, const MlpArch& expected) {
  auto err = [](const std::string& m) { return Status::Error("policy blob: " + m); };
  if (bytes.size() < 4 + 4 + 8 + 8 + 4 + 8) return err("truncated (" +
                                                       std::to_string(bytes.size()) + " bytes)");
  if (std::memcmp(bytes.data(), kMagic, 4) != 0) return err("not a policy blob (bad magic)");
  uint64_t stored_sum;
  std::memcpy(&stored_sum, bytes.data() + bytes.size() - 8, 8);
  Reader r(bytes.substr(0, bytes.size() - 8));
  char magic[4];
  r.Get(&magic);
  uint32_t format = 0, layers = 0;
  uint64_t fingerprint = 0;
  PolicyWeights w;
  r.Get(&format);
  if (format != kFormat) return err("format " + std::to_string(format) + " is not supported");
  r.Get(&w.version);
  r.Get(&fingerprint);
  if (fingerprint != expected.Fingerprint())
    return err("architecture fingerprint does not match " + expected.Name());
  r.Get(&layers);
  if (layers + 1 != expected.dims.size())
    return err("has " + std::to_string(layers) + " layers, expected " +
               std::to_string(expected.dims.size() - 1));
  w.arch = expected;
  for (uint32_t l = 0; l < layers; ++l) {
    uint32_t rows = 0, cols = 0;
    if (!r.Get(&rows) || !r.Get(&cols)) return err("truncated in layer " + std::to_string(l));
    if (static_cast<int>(rows) != expected.dims[l + 1] ||
        static_cast<int>(cols) != expected.dims[l])
      return err("layer " + std::to_string(l) + " is " + std::to_string(rows) + "x" +
                 std::to_string(cols) + ", expected " + std::to_string(expected.dims[l + 1]) +
                 "x" + std::to_string(expected.dims[l]));
    Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> m(rows, cols);
    Eigen::VectorXf b(rows);
    if (!r.GetFloats(m.data(), m.size()) || !r.GetFloats(b.data(), b.size()))
      return err("truncated in layer " + std::to_string(l));
    if (!m.allFinite() || !b.allFinite())
      return err("layer " + std::to_string(l) + " holds NaN or Inf");
    w.weight.emplace_back(m);
    w.bias.push_back(b);
  }
  if (r.pos() != bytes.size() - 8) return err("has trailing bytes");
  if (Fnv1a(bytes.data(), bytes.size() - 8) != stored_sum) return err("checksum mismatch");
  return w;
}

MlpPolicy::MlpPolicy(PolicyWeights w) : w_(std::move(w)) {
  if (num_actions() > 256) std::abort();  // LogProbs' stack buffers hold 256 actions
}

void MlpPolicy::LogProbs(const float* obs, float* log_probs) const {
  a_ = Eigen::Map<const Eigen::VectorXf>(obs, obs_dim());
  const size_t last = w_.weight.size() - 1;
  for (size_t l = 0; l < w_.weight.size(); ++l) {
    b_.noalias() = w_.weight[l] * a_;
    b_ += w_.bias[l];
    if (l < last) b_ = b_.array().tanh();
    a_.swap(b_);
  }
  // Numerically stable log-softmax.
  const float mx = a_.maxCoeff();
  const float lse = mx + std::log((a_.array() - mx).exp().sum());
  Eigen::Map<Eigen::VectorXf>(log_probs, num_actions()) = a_.array() - lse;
}

void MlpPolicy::LogProbsBatch(const float* obs, int n, float* log_probs) const {
  // Row-major n x obs_dim is column-major obs_dim x n: a column per observation.
  batch_a_ = Eigen::Map<const Eigen::MatrixXf>(obs, obs_dim(), n);
  const size_t last = w_.weight.size() - 1;
  for (size_t l = 0; l < w_.weight.size(); ++l) {
    batch_b_.noalias() = w_.weight[l] * batch_a_;
    batch_b_.colwise() += w_.bias[l];
    if (l < last) batch_b_ = batch_b_.array().tanh();
    batch_a_.swap(batch_b_);
  }
  Eigen::Map<Eigen::MatrixXf> out(log_probs, num_actions(), n);
  for (int j = 0; j < n; ++j) {
    const auto logits = batch_a_.col(j);
    const float mx = logits.maxCoeff();
    const float lse = mx + std::log((logits.array() - mx).exp().sum());
    out.col(j) = logits.array() - lse;
  }
}

int MlpPolicy::SampleFrom(const float* lp, std::mt19937_64& rng) const {
  const double u = std::uniform_real_distribution<double>(0.0, 1.0)(rng);
  double cum = 0;
  for (int i = 0; i < num_actions(); ++i) {
    cum += std::exp(static_cast<double>(lp[i]));
    if (u < cum) return i;
  }
  return num_actions() - 1;
}

int MlpPolicy::GreedyFrom(const float* lp) const {
  int a = 0;
  for (int i = 1; i < num_actions(); ++i)
    if (lp[i] > lp[a]) a = i;
  return a;
}

int MlpPolicy::EpsilonGreedyFrom(const float* lp, double epsilon, std::mt19937_64& rng) const {
  if (std::uniform_real_distribution<double>(0.0, 1.0)(rng) < epsilon)
    return std::uniform_int_distribution<int>(0, num_actions() - 1)(rng);
  return GreedyFrom(lp);
}

int MlpPolicy::Sample(const float* obs, std::mt19937_64& rng, float* log_prob) const {
  float lp[256];
  LogProbs(obs, lp);
  const int a = SampleFrom(lp, rng);
  *log_prob = lp[a];
  return a;
}

int MlpPolicy::Greedy(const float* obs, float* log_prob) const {
  float lp[256];
  LogProbs(obs, lp);
  const int a = GreedyFrom(lp);
  *log_prob = lp[a];
  return a;
}

int MlpPolicy::EpsilonGreedy(const float* obs, double epsilon, std::mt19937_64& rng) const {
  float lp[256];
  LogProbs(obs, lp);
  return EpsilonGreedyFrom(lp, epsilon, rng);
}

}  // namespace tag
