#include "services/envsim/run/run_record.h"

#include <chrono>
#include <ctime>
#include <filesystem>
#include <iomanip>
#include <sstream>

namespace tag::envsim {

namespace fs = std::filesystem;

void EpisodeAccumulator::Add(const StepResult& r) {
  ++slots_;
  reward_ += r.metrics.reward;
  coverage_ += r.metrics.coverage;
  jain_ += r.metrics.jain;
  ee_ += r.metrics.energy_efficiency_bps_per_w;
  sum_rate_ += r.metrics.sum_rate_bps;
  min_rate_ += r.metrics.min_rate_bps;
  handoffs_ += r.metrics.handoffs;
  separations_ += r.separations;
  distance_m_ += r.mean_uav_distance_m;
  alive_end_ = r.metrics.alive_uavs;
}

rollout::EpisodeRow EpisodeAccumulator::Finish() const {
  rollout::EpisodeRow row;
  const double n = slots_ > 0 ? slots_ : 1;
  row.reward = reward_;
  row.coverage = coverage_ / n;
  row.jain = jain_ / n;
  row.energy_efficiency_bps_per_w = ee_ / n;
  row.sum_rate_bps = sum_rate_ / n;
  row.min_rate_bps = min_rate_ / n;
  row.handoffs = handoffs_;
  row.alive_uavs_end = alive_end_;
  row.slots = slots_;
  row.separations = separations_;
  row.uav_distance_m = distance_m_;
  return row;
}

std::string RunFolder::MetricsHeader() {
  return "episode,method,scenario,phase,seed,reward,coverage,jain,handoffs,"
         "energy_efficiency_bps_per_w,sum_rate_bps,min_rate_bps,alive_uavs_end,policy_version,"
         "wall_time_s,slots,separations,uav_distance_m";
}

std::string RunFolder::TraceHeader(int num_uavs) {
  std::string h =
      "episode,slot,method,scenario,seed,coverage,jain,handoffs,energy_efficiency_bps_per_w,"
      "sum_rate_bps,min_rate_bps,alive_uavs,reward";
  for (int k = 0; k < num_uavs; ++k) {
    const std::string p = "uav" + std::to_string(k);
    h += "," + p + "_x," + p + "_y," + p + "_z," + p + "_alive";
  }
  return h;
}

StatusOr<RunFolder> RunFolder::Open(const std::string& dir, bool append) {
  std::error_code ec;
  fs::create_directories(fs::path(dir) / "checkpoints", ec);
  if (!ec) fs::create_directories(fs::path(dir) / "logs", ec);
  if (ec) return Status::Error("cannot create run folder '" + dir + "': " + ec.message());
  RunFolder f;
  f.dir_ = dir;
  f.append_ = append;
  const fs::path metrics = fs::path(dir) / "metrics.csv";
  const bool had_metrics = append && fs::exists(metrics) && fs::file_size(metrics) > 0;
  f.metrics_.open(metrics, append ? std::ios::app : std::ios::trunc);
  if (!f.metrics_) return Status::Error("cannot write '" + metrics.string() + "'");
  if (!had_metrics) f.metrics_ << MetricsHeader() << "\n" << std::flush;
  return f;
}

Status RunFolder::WriteConfig(const std::string& yaml) const {
  const fs::path final_path = fs::path(dir_) / "config.yaml";
  const fs::path tmp = fs::path(dir_) / "config.yaml.tmp";
  {
    std::ofstream out(tmp, std::ios::trunc);
    out << yaml;
    if (!out) return Status::Error("cannot write '" + tmp.string() + "'");
  }
  std::error_code ec;
  fs::rename(tmp, final_path, ec);
  if (ec) return Status::Error("cannot rename '" + tmp.string() + "': " + ec.message());
  return Status::Ok();
}

namespace {
std::string Plain(double v) {
  std::ostringstream os;
  os << std::setprecision(10) << v;
  std::string s = os.str();
  if (s.find('e') == std::string::npos) return s;
  // Plain decimal, as outputs.md asks (no exponent notation).
  std::ostringstream fixed;
  fixed << std::fixed << std::setprecision(12) << v;
  return fixed.str();
}
}  // namespace

Status RunFolder::AppendEpisode(const rollout::EpisodeRow& r) {
  metrics_ << r.episode << ',' << r.method << ',' << r.scenario << ',' << r.phase << ','
           << r.seed << ',' << Plain(r.reward) << ',' << Plain(r.coverage) << ','
           << Plain(r.jain) << ',' << r.handoffs << ',' << Plain(r.energy_efficiency_bps_per_w)
           << ',' << Plain(r.sum_rate_bps) << ',' << Plain(r.min_rate_bps) << ','
           << r.alive_uavs_end << ',' << r.policy_version << ',' << Plain(r.wall_time_s) << ','
           << r.slots << ',' << r.separations << ',' << Plain(r.uav_distance_m) << '\n'
           << std::flush;
  if (!metrics_) return Status::Error("cannot append to " + dir_ + "/metrics.csv");
  return Status::Ok();
}

Status RunFolder::TruncateEpisodesFrom(int64_t from) {
  const fs::path path = fs::path(dir_) / "metrics.csv";
  const fs::path tmp = fs::path(dir_) / "metrics.csv.tmp";
  metrics_.close();
  {
    std::ifstream in(path);
    std::ofstream out(tmp, std::ios::trunc);
    std::string line;
    bool header = true;
    while (std::getline(in, line)) {
      if (header) {
        out << line << "\n";
        header = false;
        continue;
      }
      const long long ep = std::atoll(line.substr(0, line.find(',')).c_str());
      if (!line.empty() && ep < from) out << line << "\n";
    }
    if (header) out << MetricsHeader() << "\n";
    if (!out) return Status::Error("cannot write '" + tmp.string() + "'");
  }
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) return Status::Error("cannot rename '" + tmp.string() + "': " + ec.message());
  metrics_.open(path, std::ios::app);
  if (!metrics_) return Status::Error("cannot reopen '" + path.string() + "'");
  return Status::Ok();
}

Status RunFolder::AppendTrace(int64_t episode, const std::string& method,
                              const std::string& scenario, uint64_t seed, const StepResult& r,
                              const UavNetworkEnv& env,
                              const std::vector<uint8_t>& alive_in_slot) {
  if (!trace_.is_open()) {
    const fs::path p = fs::path(dir_) / "trace.csv";
    const bool had = append_ && fs::exists(p) && fs::file_size(p) > 0;
    trace_.open(p, append_ ? std::ios::app : std::ios::trunc);
    if (!trace_) return Status::Error("cannot write '" + p.string() + "'");
    if (!had) trace_ << TraceHeader(env.spec().num_agents) << "\n";
  }
  const SlotMetrics& m = r.metrics;
  trace_ << episode << ',' << r.slot << ',' << method << ',' << scenario << ',' << seed << ','
         << Plain(m.coverage) << ',' << Plain(m.jain) << ',' << m.handoffs << ','
         << Plain(m.energy_efficiency_bps_per_w) << ',' << Plain(m.sum_rate_bps) << ','
         << Plain(m.min_rate_bps) << ',' << m.alive_uavs << ',' << Plain(m.reward);
  for (size_t k = 0; k < env.uavs().size(); ++k) {
    const UavState& u = env.uavs()[k];
    const bool alive = k < alive_in_slot.size() ? alive_in_slot[k] != 0 : u.alive;
    trace_ << ',' << Plain(u.pos_m.x()) << ',' << Plain(u.pos_m.y()) << ',' << Plain(u.pos_m.z())
           << ',' << (alive ? 1 : 0);
  }
  trace_ << '\n';
  if (r.done) trace_.flush();
  if (!trace_) return Status::Error("cannot append to " + dir_ + "/trace.csv");
  return Status::Ok();
}

Status RunFolder::AppendUsers(int64_t episode, int slot, const UavNetworkEnv& env) {
  if (!users_.is_open()) {
    const fs::path p = fs::path(dir_) / "users.csv";
    const bool had = append_ && fs::exists(p) && fs::file_size(p) > 0;
    users_.open(p, append_ ? std::ios::app : std::ios::trunc);
    if (!users_) return Status::Error("cannot write '" + p.string() + "'");
    if (!had) users_ << "episode,slot,user,x_m,y_m,serving_node\n";
  }
  const UserPositions& u = env.users();
  const std::vector<int>& serving = env.serving_nodes();
  for (int i = 0; i < u.size(); ++i)
    users_ << episode << ',' << slot << ',' << i << ',' << Plain(u.x_m[i]) << ','
           << Plain(u.y_m[i]) << ',' << (i < static_cast<int>(serving.size()) ? serving[i] : -1)
           << '\n';
  users_.flush();
  if (!users_) return Status::Error("cannot append to " + dir_ + "/users.csv");
  return Status::Ok();
}

std::string DefaultRunName(const std::string& method, const std::string& scenario,
                           uint64_t seed) {
  const std::time_t now = std::chrono::system_clock::to_time_t(std::chrono::system_clock::now());
  std::tm tm{};
  gmtime_r(&now, &tm);
  std::ostringstream os;
  os << method << "-" << scenario << "-s" << seed << "-" << std::put_time(&tm, "%Y%m%d-%H%M%S");
  return os.str();
}

}  // namespace tag::envsim
