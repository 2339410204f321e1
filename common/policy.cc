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

StatusOr<PolicyArch> PolicyArch::OfKind(const std::string& kind, int obs_dim, int num_actions,
                                        int hidden) {
  if (kind == "mlp") return Mlp(obs_dim, num_actions, hidden);
  if (kind == "attention") {
    if (obs_dim < kNonNeighbourSize || (obs_dim - kNonNeighbourSize) % kNeighbourSize != 0)
      return Status::Error("an attention policy needs the spec's observation layout; " +
                           std::to_string(obs_dim) + " inputs are not 19 + 7 per neighbour");
    return Attention(obs_dim, num_actions, hidden);
  }
  return Status::Error("unknown policy architecture '" + kind + "' (expected mlp or attention)");
}

std::string PolicyArch::KindName() const { return kind == Kind::kMlp ? "mlp" : "attention"; }

std::vector<std::pair<int, int>> PolicyArch::LayerShapes() const {
  std::vector<std::pair<int, int>> out;
  if (kind == Kind::kMlp) {
    for (size_t l = 0; l + 1 < dims.size(); ++l) out.emplace_back(dims[l + 1], dims[l]);
    return out;
  }
  const int h = dims[1], d = dims[2], a = dims[3];
  const int ego_in = obs_dim() - kNeighbourSize * neighbour_slots();
  out = {{h, ego_in}, {h, kNeighbourFeatures}, {d, h}, {d, h}, {h, h}, {h, 2 * h}, {a, h}};
  return out;
}

std::string PolicyArch::Name() const {
  std::string s = KindName() + "-tanh:";
  for (size_t i = 0; i < dims.size(); ++i) {
    if (i) s += '-';
    s += std::to_string(dims[i]);
  }
  return s;
}

uint64_t PolicyArch::Fingerprint() const {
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

StatusOr<PolicyWeights> DecodePolicyBlob(std::string_view bytes, const PolicyArch& expected) {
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
  if (fingerprint != expected.Fingerprint()) {
    // Name the other kind when the blob is its policy of the same sizes: a
    // user who started mlp actors on attention weights sees why at once.
    for (const char* kind : {"mlp", "attention"}) {
      StatusOr<PolicyArch> other =
          PolicyArch::OfKind(kind, expected.obs_dim(), expected.num_actions(), expected.dims[1]);
      if (other.ok() && other->kind != expected.kind && other->Fingerprint() == fingerprint)
        return err("holds an " + other->KindName() + " policy (" + other->Name() +
                   "), expected an " + expected.KindName() + " policy (" + expected.Name() + ")");
    }
    return err("architecture fingerprint does not match " + expected.Name());
  }
  r.Get(&layers);
  const std::vector<std::pair<int, int>> shapes = expected.LayerShapes();
  if (layers != shapes.size())
    return err("has " + std::to_string(layers) + " layers, expected " +
               std::to_string(shapes.size()));
  w.arch = expected;
  for (uint32_t l = 0; l < layers; ++l) {
    uint32_t rows = 0, cols = 0;
    if (!r.Get(&rows) || !r.Get(&cols)) return err("truncated in layer " + std::to_string(l));
    if (static_cast<int>(rows) != shapes[l].first || static_cast<int>(cols) != shapes[l].second)
      return err("layer " + std::to_string(l) + " is " + std::to_string(rows) + "x" +
                 std::to_string(cols) + ", expected " + std::to_string(shapes[l].first) + "x" +
                 std::to_string(shapes[l].second));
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

ActorPolicy::ActorPolicy(PolicyWeights w) : w_(std::move(w)) {
  // The stack buffers hold 256 actions and 256 neighbour slots.
  if (num_actions() > 256 ||
      (w_.arch.kind == PolicyArch::Kind::kAttention && w_.arch.neighbour_slots() > 256))
    std::abort();
}

void ActorPolicy::LogProbs(const float* obs, float* log_probs) const {
  LogProbsBatch(obs, 1, log_probs);
}

void ActorPolicy::MlpLogits(const float* obs, int n) const {
  // Row-major n x obs_dim is column-major obs_dim x n: a column per observation.
  batch_a_ = Eigen::Map<const Eigen::MatrixXf>(obs, obs_dim(), n);
  const size_t last = w_.weight.size() - 1;
  for (size_t l = 0; l < w_.weight.size(); ++l) {
    batch_b_.noalias() = w_.weight[l] * batch_a_;
    batch_b_.colwise() += w_.bias[l];
    if (l < last) batch_b_ = batch_b_.array().tanh();
    batch_a_.swap(batch_b_);
  }
}

void ActorPolicy::AttentionLogits(const float* obs, int n) const {
  using A = PolicyArch;
  const int od = obs_dim(), slots = w_.arch.neighbour_slots();
  const int after = A::kNeighbourOffset + A::kNeighbourSize * slots;  // the user cues
  const int ego_dim = od - A::kNeighbourSize * slots, h = w_.arch.dims[1];
  const float inv_sqrt_d = 1.0f / std::sqrt(static_cast<float>(w_.arch.dims[2]));
  ego_in_.resize(ego_dim, n);
  neighbour_in_.resize(A::kNeighbourFeatures, static_cast<Eigen::Index>(n) * slots);
  present_.resize(static_cast<size_t>(n) * slots);
  for (int j = 0; j < n; ++j) {
    const float* o = obs + static_cast<size_t>(j) * od;
    ego_in_.col(j).head(A::kNeighbourOffset) =
        Eigen::Map<const Eigen::VectorXf>(o, A::kNeighbourOffset);
    ego_in_.col(j).tail(od - after) = Eigen::Map<const Eigen::VectorXf>(o + after, od - after);
    for (int s = 0; s < slots; ++s) {
      const float* slot = o + A::kNeighbourOffset + A::kNeighbourSize * s;
      neighbour_in_.col(j * slots + s) =
          Eigen::Map<const Eigen::VectorXf>(slot, A::kNeighbourFeatures);
      present_[j * slots + s] = slot[A::kNeighbourFeatures] > 0.5f;
    }
  }
  auto layer = [&](int l, const Eigen::MatrixXf& in, Eigen::MatrixXf& out) {
    out.noalias() = w_.weight[l] * in;
    out.colwise() += w_.bias[l];
  };
  layer(0, ego_in_, h_ego_);
  h_ego_ = h_ego_.array().tanh();
  layer(1, neighbour_in_, h_neighbour_);
  h_neighbour_ = h_neighbour_.array().tanh();
  layer(2, h_ego_, query_);
  layer(3, h_neighbour_, key_);
  layer(4, h_neighbour_, value_);
  fused_.resize(2 * h, n);
  fused_.topRows(h) = h_ego_;
  float score[256];
  for (int j = 0; j < n; ++j) {
    float mx = -INFINITY;
    for (int s = 0; s < slots; ++s) {
      if (!present_[j * slots + s]) continue;
      score[s] = query_.col(j).dot(key_.col(j * slots + s)) * inv_sqrt_d;
      mx = std::max(mx, score[s]);
    }
    auto pooled = fused_.col(j).tail(h);
    pooled.setZero();
    if (mx == -INFINITY) continue;  // no neighbour present: nothing to pool
    float total = 0;
    for (int s = 0; s < slots; ++s)
      if (present_[j * slots + s]) total += score[s] = std::exp(score[s] - mx);
    for (int s = 0; s < slots; ++s)
      if (present_[j * slots + s]) pooled += (score[s] / total) * value_.col(j * slots + s);
  }
  layer(5, fused_, batch_b_);
  batch_b_ = batch_b_.array().tanh();
  layer(6, batch_b_, batch_a_);
}

void ActorPolicy::LogProbsBatch(const float* obs, int n, float* log_probs) const {
  if (w_.arch.kind == PolicyArch::Kind::kMlp)
    MlpLogits(obs, n);
  else
    AttentionLogits(obs, n);
  Eigen::Map<Eigen::MatrixXf> out(log_probs, num_actions(), n);
  for (int j = 0; j < n; ++j) {
    const auto logits = batch_a_.col(j);
    const float mx = logits.maxCoeff();
    const float lse = mx + std::log((logits.array() - mx).exp().sum());
    out.col(j) = logits.array() - lse;
  }
}

int ActorPolicy::SampleAt(const float* lp, double u) const {
  double cum = 0;
  for (int i = 0; i < num_actions(); ++i) {
    cum += std::exp(static_cast<double>(lp[i]));
    if (u < cum) return i;
  }
  return num_actions() - 1;
}

int ActorPolicy::GreedyFrom(const float* lp) const {
  int a = 0;
  for (int i = 1; i < num_actions(); ++i)
    if (lp[i] > lp[a]) a = i;
  return a;
}

int ActorPolicy::Sample(const float* obs, std::mt19937_64& rng, float* log_prob) const {
  float lp[256];
  LogProbs(obs, lp);
  const int a = SampleFrom(lp, rng);
  *log_prob = lp[a];
  return a;
}

int ActorPolicy::Greedy(const float* obs, float* log_prob) const {
  float lp[256];
  LogProbs(obs, lp);
  const int a = GreedyFrom(lp);
  *log_prob = lp[a];
  return a;
}

int ActorPolicy::EpsilonGreedy(const float* obs, double epsilon, std::mt19937_64& rng) const {
  float lp[256];
  LogProbs(obs, lp);
  return EpsilonGreedyFrom(lp, epsilon, rng);
}

}  // namespace tag

namespace tag {

StatusOr<PolicyWeights> DecodePolicyBlobAnyFleet(std::string_view bytes, const PolicyArch& expected) {
  StatusOr<PolicyWeights> same = DecodePolicyBlob(bytes, expected);
  if (same.ok() || bytes.size() < 24 || std::memcmp(bytes.data(), kMagic, 4) != 0) return same;
  uint64_t fingerprint = 0;
  std::memcpy(&fingerprint, bytes.data() + 16, 8);  // after magic, format, version
  const int hidden = expected.dims[1];
  for (int fleet = 1; fleet <= 1024; ++fleet) {
    const int obs_dim = PolicyArch::kNonNeighbourSize + PolicyArch::kNeighbourSize * (fleet - 1);
    for (const char* kind : {"mlp", "attention"}) {
      StatusOr<PolicyArch> trained = PolicyArch::OfKind(kind, obs_dim, expected.num_actions(), hidden);
      if (!trained.ok() || trained->Fingerprint() != fingerprint) continue;
      if (trained->kind != expected.kind) return same;  // the other kind: DecodePolicyBlob says so
      const int expected_fleet = expected.neighbour_slots() + 1;
      if (trained->kind == PolicyArch::Kind::kMlp)
        return Status::Error("policy blob: an mlp policy trained on a fleet of " + std::to_string(fleet) +
                             " UAVs (" + trained->Name() + ") cannot fly a fleet of " +
                             std::to_string(expected_fleet) +
                             ": its first layer is as wide as its fleet's observation; only the "
                             "attention actor flies another fleet size");
      StatusOr<PolicyWeights> w = DecodePolicyBlob(bytes, *trained);
      if (!w.ok()) return w;
      w->arch = expected;  // the same layers, over this fleet's neighbour slots
      return w;
    }
  }
  return same;
}

}  // namespace tag
