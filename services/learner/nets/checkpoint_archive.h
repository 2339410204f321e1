// What every learner's checkpoint archive holds: its networks and optimisers
// as named parts, and besides them the
// policy version, the RNG, an optional extra string (the session's JSON),
// and the write-then-rename that keeps a half-written file out of sight.
#ifndef SERVICES_LEARNER_NETS_CHECKPOINT_ARCHIVE_H_
#define SERVICES_LEARNER_NETS_CHECKPOINT_ARCHIVE_H_

#include <torch/torch.h>

#include <cstdint>
#include <filesystem>
#include <random>
#include <sstream>
#include <string>

#include "services/learner/nets/flat_adam.h"

namespace tag::learn {

// A module's or an optimiser's state as the sub-archive `key` of `ar`.
inline void WritePart(torch::serialize::OutputArchive& ar, const std::string& key,
                      const torch::nn::Module& module) {
  torch::serialize::OutputArchive part;
  module.save(part);
  ar.write(key, part);
}
inline void WritePart(torch::serialize::OutputArchive& ar, const std::string& key,
                      const FlatAdam& opt) {
  torch::serialize::OutputArchive part;
  opt.Save(part);
  ar.write(key, part);
}
inline void ReadPart(torch::serialize::InputArchive& ar, const std::string& key,
                     torch::nn::Module& module) {
  torch::serialize::InputArchive part;
  ar.read(key, part);
  module.load(part);
}
// After the modules it optimises were read (FlatAdam::Rebind first).
inline void ReadPart(torch::serialize::InputArchive& ar, const std::string& key, FlatAdam& opt) {
  torch::serialize::InputArchive part;
  ar.read(key, part);
  opt.Load(part);
}

inline void WriteVersionAndRng(torch::serialize::OutputArchive& ar, uint64_t policy_version,
                               const std::mt19937_64& rng, const std::string& extra_key,
                               const std::string& extra_value) {
  ar.write("policy_version", torch::tensor({static_cast<int64_t>(policy_version)}));
  std::ostringstream text;
  text << rng;
  ar.write("rng", c10::IValue(text.str()));
  if (!extra_key.empty()) ar.write(extra_key, c10::IValue(extra_value));
}

// Restores what WriteVersionAndRng wrote; returns the extra value ("" without a key).
inline std::string ReadVersionAndRng(torch::serialize::InputArchive& ar, uint64_t* policy_version,
                                     std::mt19937_64* rng, const std::string& extra_key) {
  torch::Tensor pv;
  ar.read("policy_version", pv);
  *policy_version = static_cast<uint64_t>(pv[0].item<int64_t>());
  c10::IValue text;
  ar.read("rng", text);
  std::istringstream in(text.toStringRef());
  in >> *rng;
  if (extra_key.empty()) return "";
  c10::IValue extra;
  ar.read(extra_key, extra);
  return extra.toStringRef();
}

// Writes `ar` to a temp file, then renames it: a reader never sees a
// half-written checkpoint.
inline void SaveArchiveAtomically(torch::serialize::OutputArchive& ar, const std::string& path) {
  const std::string tmp = path + ".tmp";
  ar.save_to(tmp);
  std::filesystem::rename(tmp, path);
}

}  // namespace tag::learn

#endif  // SERVICES_LEARNER_NETS_CHECKPOINT_ARCHIVE_H_
