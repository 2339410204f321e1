// RunSummary: what a service says about its run when it exits, for tools to
// read (deploy/tagtools/runs.py) instead of its log's sentences.  One JSON
// object: "service" and whatever the service sets (counters, quantiles, the
// DDS drops by topic and reason), written atomically to the file given by
// its --summary flag.
//
//   RunSummary s("envsim");
//   s["slots"] = 25000;
//   s["round_trip_us"] = {{"p50", 340.0}, {"p99", 970.0}};
//   Status ok = s.Write("runs/x/logs/envsim0.summary.json");
#ifndef COMMON_RUN_SUMMARY_H_
#define COMMON_RUN_SUMMARY_H_

#include <nlohmann/json.hpp>
#include <string>

#include "common/status.h"

namespace tag {

class RunSummary {
 public:
  explicit RunSummary(const std::string& service) { json_["service"] = service; }
  nlohmann::json& operator[](const std::string& key) { return json_[key]; }
  // "drops": {topic: {"schema_version", "unparsable", "bad_content"}}, what
  // one reader's topic dropped by reason (adds to what the topic has).
  void AddDrops(const std::string& topic, uint64_t schema_version, uint64_t unparsable,
                uint64_t bad_content);

  const nlohmann::json& json() const { return json_; }
  // Writes the summary to `path` (a temporary file renamed over it); an
  // empty path writes nothing.
  Status Write(const std::string& path) const;

 private:
  nlohmann::json json_;
};

}  // namespace tag

#endif  // COMMON_RUN_SUMMARY_H_
