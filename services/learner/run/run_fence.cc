#include "services/learner/run/run_fence.h"

#include <signal.h>
#include <unistd.h>

#include <cerrno>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <thread>

namespace tag::learn {

namespace fs = std::filesystem;

namespace {

struct FenceFile {
  std::string holder;
  bool released = false;
};

// The fence's two lines, "holder TOKEN" and "state held|released"; a
// missing or unreadable file holds nobody.
FenceFile Read(const std::string& path) {
  FenceFile f;
  std::ifstream in(path);
  std::string key, value;
  while (in >> key >> value) {
    if (key == "holder") f.holder = value;
    if (key == "state") f.released = value == "released";
  }
  return f;
}

// Renamed into place: a reader sees the old fence or the new one, whole.
Status Write(const std::string& path, const std::string& token, bool released) {
  const std::string tmp = path + "." + std::to_string(getpid()) + ".tmp";
  {
    std::ofstream out(tmp, std::ios::trunc);
    out << "holder " << token << "\nstate " << (released ? "released" : "held") << "\n";
    if (!out) return Status::Error("cannot write '" + tmp + "'");
  }
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) return Status::Error("cannot replace '" + path + "': " + ec.message());
  return Status::Ok();
}

std::string HostName() {
  char host[256] = {};
  gethostname(host, sizeof host - 1);
  std::string h = host[0] ? host : "host";
  for (char& c : h)
    if (c == ' ' || c == '/' || c == '\n' || c == '\t') c = '_';
  return h;
}

// A token is HOST/PID/RANDOM.  Its holder is surely gone if it ran on this
// host (same UTS name) and no process has its pid now; a process elsewhere,
// or alive here (stopped, or cut off from the network), may still write.
bool HolderSurelyGone(const std::string& token) {
  const size_t a = token.find('/'), b = token.find('/', a + 1);
  if (a == std::string::npos || b == std::string::npos || token.substr(0, a) != HostName())
    return false;
  try {
    const pid_t pid = static_cast<pid_t>(std::stol(token.substr(a + 1, b - a - 1)));
    return pid > 0 && kill(pid, 0) == -1 && errno == ESRCH;
  } catch (const std::exception&) {
    return false;
  }
}

std::string NewToken() {
  std::ostringstream s;
  s << HostName() << "/" << getpid() << "/" << std::hex
    << (static_cast<uint64_t>(std::random_device{}()) << 32 | std::random_device{}());
  return s.str();
}

}  // namespace

StatusOr<RunFence> RunFence::Claim(const std::string& run_dir, std::chrono::milliseconds grace,
                                   Claimed* claimed) {
  std::error_code ec;
  fs::create_directories(run_dir, ec);
  if (ec) return Status::Error("cannot create '" + run_dir + "': " + ec.message());
  RunFence fence;
  fence.path_ = (fs::path(run_dir) / kFileName).string();
  fence.token_ = NewToken();
  const FenceFile before = Read(fence.path_);
  if (Status s = Write(fence.path_, fence.token_, false); !s.ok()) return s;
  const bool take_over = !before.holder.empty() && !before.released;
  const bool wait = take_over && !HolderSurelyGone(before.holder);
  if (claimed) *claimed = Claimed{take_over ? before.holder : "", wait};
  if (wait) std::this_thread::sleep_for(grace);
  // Two claims at once: the later rename won; the other learns it here.
  if (Status s = fence.Check(); !s.ok()) return s;
  return fence;
}

Status RunFence::Check() const {
  const FenceFile f = Read(path_);
  if (f.holder == token_) return Status::Ok();
  return Status::Error("the run folder is now another learner's ('" + path_ + "' holds " +
                       (f.holder.empty() ? std::string("nobody") : f.holder) + ", not " + token_ +
                       "): taken over, so this learner writes nothing more");
}

void RunFence::Release() const {
  if (Check().ok()) (void)Write(path_, token_, true);  // best effort: a claim then waits
}

}  // namespace tag::learn
