#include "services/learner/run/checkpoint_files.h"

#include <algorithm>
#include <fstream>
#include <regex>

namespace tag::learn {

namespace fs = std::filesystem;

std::vector<fs::path> CheckpointsNewestFirst(const fs::path& dir) {
  std::vector<std::pair<long long, fs::path>> found;
  const std::regex name("ckpt-([0-9]+)\\.pt");
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    std::smatch m;
    const std::string f = e.path().filename().string();
    if (std::regex_match(f, m, name)) found.emplace_back(std::stoll(m[1]), e.path());
  }
  std::sort(found.rbegin(), found.rend());
  std::vector<fs::path> out;
  for (auto& [n, p] : found) out.push_back(p);
  return out;
}

fs::path CheckpointPath(const fs::path& dir, int64_t episodes_done) {
  return dir / ("ckpt-" + std::to_string(episodes_done) + ".pt");
}

void KeepNewestCheckpoints(const fs::path& dir, size_t keep) {
  const auto all = CheckpointsNewestFirst(dir);
  std::error_code ec;
  for (size_t i = keep; i < all.size(); ++i) fs::remove(all[i], ec);
}

void SetAsideCheckpoint(const fs::path& path) {
  std::error_code ec;
  fs::rename(path, path.string() + ".bad", ec);
}

std::string PolicyFilePath(const std::string& run_dir) {
  return (fs::path(run_dir) / "policy.tagw").string();
}

Status WritePolicyFile(const std::string& run_dir, const PolicyWeights& w) {
  return WritePolicyBlobFile(PolicyFilePath(run_dir), w);
}

Status WritePolicyBlobFile(const std::string& path, const PolicyWeights& w) {
  const std::string tmp = path + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    const std::string blob = EncodePolicyBlob(w);
    out.write(blob.data(), static_cast<std::streamsize>(blob.size()));
    if (!out.flush()) return Status::Error("cannot write '" + tmp + "'");
  }
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) return Status::Error("cannot rename '" + tmp + "': " + ec.message());
  return Status::Ok();
}

}  // namespace tag::learn
