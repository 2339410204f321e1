#include "common/run_summary.h"

#include <cstdio>
#include <fstream>

namespace tag {

void RunSummary::AddDrops(const std::string& topic, uint64_t schema_version, uint64_t unparsable,
                          uint64_t bad_content) {
  nlohmann::json& t = json_["drops"][topic];
  if (!t.is_object()) t = nlohmann::json::object();
  t["schema_version"] = t.value("schema_version", uint64_t{0}) + schema_version;
  t["unparsable"] = t.value("unparsable", uint64_t{0}) + unparsable;
  t["bad_content"] = t.value("bad_content", uint64_t{0}) + bad_content;
}

Status RunSummary::Write(
const std::string& path) const {
  if (path.empty()) return Status::Ok();
  const std::string tmp = path + ".tmp";
  {
    std::ofstream out(tmp);
    out << json_.dump(2) << '\n';
    if (!out) return Status::Error("cannot write the summary '" + tmp + "'");
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0)
    return Status::Error("cannot move the summary to '" + path + "'");
  return Status::Ok();
}

}  // namespace tag
